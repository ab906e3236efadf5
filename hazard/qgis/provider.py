"""The Processing provider ``debrisflow``: its algorithms (:mod:`.algorithms`) and its one setting, the
``debrisflow`` command to run (Processing > Options > Providers > debrisflow; empty: the one
``debrisflow qgis-install`` recorded in the profile, else the one on PATH)."""

from pathlib import Path

from qgis.core import QgsApplication, QgsProcessingProvider

from .command import find_command

#: The provider's id, the prefix of its algorithms' ids (``debrisflow:run``).
PROVIDER_ID = "debrisflow"
#: The setting holding the command.
COMMAND_SETTING = "DEBRISFLOW_COMMAND"


def command_setting() -> str:
    """The setting's value ('' when unset or when Processing's settings are not there)."""
    try:
        from processing.core.ProcessingConfig import ProcessingConfig
    except ImportError:
        return ""
    value = ProcessingConfig.getSetting(COMMAND_SETTING)
    return str(value) if value else ""


def command() -> str | None:
    """The ``debrisflow`` command the algorithms run (:func:`.command.find_command`)."""
    return find_command(command_setting(), Path(QgsApplication.qgisSettingsDirPath()))


class DebrisflowProvider(QgsProcessingProvider):
    def id(self):
        return PROVIDER_ID

    def name(self):
        return "debrisflow"

    def longName(self):
        return "debrisflow: debris-flow hazard maps"

    def icon(self):
        return QgsApplication.getThemeIcon("/processingAlgorithm.svg")

    def load(self):
        try:
            from processing.core.ProcessingConfig import ProcessingConfig, Setting
        except ImportError:  # Processing's settings come with its plugin; without it the algorithms still run
            self.refreshAlgorithms()
            return True
        ProcessingConfig.settingIcons[self.name()] = self.icon()
        ProcessingConfig.addSetting(Setting(
            self.name(), COMMAND_SETTING, "debrisflow command (empty: found on PATH or as qgis-install recorded)",
            "", valuetype=Setting.FILE))
        ProcessingConfig.readSettings()
        self.refreshAlgorithms()
        return True

    def unload(self):
        try:
            from processing.core.ProcessingConfig import ProcessingConfig
        except ImportError:
            return
        ProcessingConfig.removeSetting(COMMAND_SETTING)

    def loadAlgorithms(self):
        from .algorithms import ALGORITHMS

        for alg in ALGORITHMS:
            self.addAlgorithm(alg())
