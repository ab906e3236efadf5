"""The plugin QGIS loads: it registers the Processing provider (:mod:`.provider`) and removes it on unload."""

from qgis.core import QgsApplication

from .provider import DebrisflowProvider


class DebrisflowPlugin:
    def __init__(self, iface):
        self.iface = iface
        self.provider = None

    def initProcessing(self):
        self.provider = DebrisflowProvider()
        QgsApplication.processingRegistry().addProvider(self.provider)

    def initGui(self):
        self.initProcessing()

    def unload(self):
        if self.provider is not None:
            QgsApplication.processingRegistry().removeProvider(self.provider)
            self.provider = None
