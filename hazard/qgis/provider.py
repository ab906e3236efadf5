"""The Processing provider ``debrisflow``: its algorithms (:mod:`.algorithms`) and its one setting, the
``debrisflow`` command to run (:mod:`.settings`)."""

from qgis.core import QgsApplication, QgsProcessingProvider

from .settings import COMMAND_SETTING

#: The provider's id, the prefix of its algorithms' ids (``debrisflow:run``).
PROVIDER_ID = "debrisflow"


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
