"""The scene: its file and keys, their checks, the intensity class tables, the shipped demo scene.

Its modules are imported on first use (``hazard.scene.<module>`` after ``import hazard``), not by importing this
package."""

from ..common.lazy import submodules

__getattr__ = submodules(__name__)
