"""The QGIS plugin: a Processing provider whose algorithms run the ``debrisflow`` command of the user's own
environment as a separate process (``run`` from a scene file or from layers, ``zones``, ``ensemble``,
``optimise``, ``fit``, ``run --convergence``) and load a run's outputs as one layer group, styled.

``debrisflow qgis-install`` links this folder into a QGIS profile as the plugin ``debrisflow_qgis``
(:mod:`hazard.qgis.install`). Inside QGIS the folder is a package of its own, run by QGIS's Python, which has
neither ``hazard`` nor ``debrisflow``: its modules import only each other, the standard library and QGIS. Only
:mod:`~hazard.qgis.plugin`, :mod:`~hazard.qgis.provider`, :mod:`~hazard.qgis.settings`,
:mod:`~hazard.qgis.algorithms` and :mod:`~hazard.qgis.layers` import QGIS, and nothing imports them outside QGIS; ``import hazard`` never needs it.
"""


def classFactory(iface):
    """QGIS's entry point of a plugin."""
    from .plugin import DebrisflowPlugin

    return DebrisflowPlugin(iface)
