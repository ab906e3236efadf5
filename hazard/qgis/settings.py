"""The provider's one setting, the ``debrisflow`` command to run (Processing > Options > Providers > debrisflow;
empty: the one ``debrisflow qgis-install`` recorded in the profile, else the one on PATH)."""

from pathlib import Path

from qgis.core import QgsApplication

from .command import find_command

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
