"""The provider's algorithms, one per command: each builds the command line of ``debrisflow`` from its parameters,
runs it as a separate process (:func:`.command.run`: progress into the dialog, Cancel as SIGINT), reports the
command's own message when it refuses an input (exit 2) and loads the output folder as one layer group
(:func:`.layers.load_outputs`).

``run_layers`` writes a scene file of the layers and parameters picked (:mod:`.scenefile`) into the output folder
with the layers exported to ``scene-layers.gpkg`` beside it, and runs that scene file there."""

import shlex
from pathlib import Path

from qgis.core import (
    QgsCoordinateTransformContext,
    QgsProcessing,
    QgsProcessingAlgorithm,
    QgsProcessingException,
    QgsProcessingOutputFile,
    QgsProcessingOutputFolder,
    QgsProcessingParameterBoolean,
    QgsProcessingParameterEnum,
    QgsProcessingParameterField,
    QgsProcessingParameterFile,
    QgsProcessingParameterFolderDestination,
    QgsProcessingParameterNumber,
    QgsProcessingParameterRasterLayer,
    QgsProcessingParameterString,
    QgsProcessingParameterVectorLayer,
    QgsVectorFileWriter,
)

from . import scenefile
from .command import failure, run
from .settings import command

NUMBER = QgsProcessingParameterNumber.Double
INTEGER = QgsProcessingParameterNumber.Integer
EXTRA_HELP = ("further options of the command, as typed on the command line (e.g. --workers 2 --seed 3)")


class _Command(QgsProcessingAlgorithm):
    """What every algorithm shares: running the command, its error, loading the output folder."""

    NAME = ""
    LABEL = ""
    HELP = ""
    #: whether the algorithm offers to load its output folder
    LOADS = True

    def __init__(self):
        super().__init__()
        self._folder = None
        self._load = False
        self._results = {}

    def name(self):
        return self.NAME

    def displayName(self):
        return self.LABEL

    def shortHelpString(self):
        return self.HELP

    def createInstance(self):
        return type(self)()

    def flags(self):
        return super().flags() | QgsProcessingAlgorithm.FlagCanCancel

    # -------------------------------------------------------------------------------------------- parameters
    def _number(self, name, label, default=None, *, optional=False, kind=NUMBER, minimum=None):
        p = QgsProcessingParameterNumber(name, label, kind, default, optional)
        if minimum is not None:
            p.setMinimum(minimum)
        self.addParameter(p)

    def _common_tail(self, output_label="Output folder"):
        self.addParameter(QgsProcessingParameterString("EXTRA", "Further command-line options", optional=True))
        self.addParameter(QgsProcessingParameterFolderDestination("OUTPUT", output_label))
        if self.LOADS:
            self.addParameter(QgsProcessingParameterBoolean("LOAD", "Open the outputs as a layer group", True))
        self.addOutput(QgsProcessingOutputFolder("OUTPUT_FOLDER", "Output folder"))

    @staticmethod
    def _given(parameters, name) -> bool:
        v = parameters.get(name)
        return v is not None and v != ""

    def _opt_number(self, parameters, name, context):
        return self.parameterAsDouble(parameters, name, context) if self._given(parameters, name) else None

    def _extra(self, parameters, context) -> list[str]:
        return shlex.split(self.parameterAsString(parameters, "EXTRA", context) or "")

    def _out(self, parameters, context) -> str:
        return self.parameterAsFileOutput(parameters, "OUTPUT", context)

    # -------------------------------------------------------------------------------------------- running
    def execute(self, args, feedback, *, cwd=None):
        """Run ``debrisflow ARGS``; raise the command's message as the algorithm's error when it fails."""
        exe = command()
        if exe is None:
            raise QgsProcessingException(
                "no debrisflow command found: install the toolkit (pip install debrisflow) in a Python environment "
                "and put its debrisflow on PATH, or name it in Processing > Options > Providers > debrisflow")
        argv = [exe, *[str(a) for a in args]]
        feedback.pushCommandInfo(" ".join(shlex.quote(a) for a in argv))

        def line(stream, text):
            if text.strip():
                feedback.pushConsoleInfo(text)

        try:
            outcome = run(argv, on_line=line, on_progress=lambda f: feedback.setProgress(100.0 * f),
                          cancelled=feedback.isCanceled, cwd=cwd)
        except OSError as exc:
            raise QgsProcessingException(
                f"cannot run {exe} ({exc.strerror or exc}): name the debrisflow command of the environment the "
                "toolkit is installed in, in Processing > Options > Providers > debrisflow") from None
        message = failure(outcome)
        if message is not None:
            raise QgsProcessingException(message)
        return outcome

    def postProcessAlgorithm(self, context, feedback):
        if self._folder is not None and self._load and Path(self._folder).is_dir():
            from .layers import load_outputs

            if load_outputs(self._folder, context.project()) is None:
                feedback.pushInfo(f"nothing in {self._folder} to open as layers")
        return dict(self._results)

    def _finish(self, folder, parameters, context):
        self._folder = str(folder)
        self._load = self.LOADS and self.parameterAsBoolean(parameters, "LOAD", context)
        self._results = {"OUTPUT_FOLDER": self._folder}
        return self._results


def _scene_param(alg):
    alg.addParameter(QgsProcessingParameterFile("SCENE", "Scene file", extension="toml"))


def _spacing_params(alg):
    alg._number("NODE_SPACING", "Node spacing (m; empty: the scene's)", optional=True, minimum=0.0)
    alg._number("END_TIME", "End time (s; empty: the scene's)", optional=True, minimum=0.0)


def _spacing_args(alg, parameters, context) -> list[str]:
    args = []
    for name, option in (("NODE_SPACING", "--node-spacing"), ("END_TIME", "--end-time")):
        v = alg._opt_number(parameters, name, context)
        if v is not None:
            args += [option, repr(v)]
    return args


# ------------------------------------------------------------------------------------------------------ run
class RunScene(_Command):
    NAME = "run"
    LABEL = "Run a scene file"
    HELP = ("Runs a scene file (docs/scenes.md) with `debrisflow run` and opens its maps, measures and zones as one "
            "layer group. The output folder must be new, empty, or hold this program's earlier outputs (tick "
            "Overwrite to write beside other files; they are kept).")

    def initAlgorithm(self, config=None):
        _scene_param(self)
        _spacing_params(self)
        self.addParameter(QgsProcessingParameterBoolean("OVERWRITE", "Overwrite (write beside other files)", False))
        self._common_tail()

    def processAlgorithm(self, parameters, context, feedback):
        scene = self.parameterAsFile(parameters, "SCENE", context)
        out = self._out(parameters, context)
        args = ["run", scene, "--out", out, *_spacing_args(self, parameters, context)]
        if self.parameterAsBoolean(parameters, "OVERWRITE", context):
            args.append("--overwrite")
        self.execute(args + self._extra(parameters, context), feedback)
        return self._finish(out, parameters, context)


def _export(layer, gpkg: Path, name: str, context) -> None:
    """Write ``layer`` into ``gpkg`` as layer ``name`` (the file is created by the first layer)."""
    options = QgsVectorFileWriter.SaveVectorOptions()
    options.driverName = "GPKG"
    options.layerName = name
    options.actionOnExistingFile = (QgsVectorFileWriter.CreateOrOverwriteLayer if gpkg.exists()
                                    else QgsVectorFileWriter.CreateOrOverwriteFile)
    transform = context.transformContext() if context is not None else QgsCoordinateTransformContext()
    result = QgsVectorFileWriter.writeAsVectorFormatV3(layer, str(gpkg), transform, options)
    if result[0] != QgsVectorFileWriter.NoError:
        raise QgsProcessingException(f"could not write layer {layer.name()!r} to {gpkg}: {result[1]}")


def _raster_file(layer) -> str:
    path = layer.source().split("|")[0]
    if not Path(path).is_file():
        raise QgsProcessingException(f"the DTM layer {layer.name()!r} is not a raster file ({layer.source()}): "
                                     "save it as a GeoTIFF and pick that")
    return path


class RunLayers(_Command):
    NAME = "run_layers"
    LABEL = "Run from layers"
    HELP = ("Runs the layers picked here: a DTM, release polygons with their thickness, and optional screens, dams, "
            "inflow lines, resistance areas, checkpoint lines and a path line, with the material law and its "
            "parameters. Writes the scene file it ran (scene.toml, with the layers in scene-layers.gpkg) into the "
            "output folder with the outputs, so that `debrisflow run scene.toml` repeats it.")

    def initAlgorithm(self, config=None):
        poly, line = [QgsProcessing.TypeVectorPolygon], [QgsProcessing.TypeVectorLine]
        self.addParameter(QgsProcessingParameterRasterLayer("DTM", "DTM (projected CRS, metres)"))
        self.addParameter(QgsProcessingParameterVectorLayer("RELEASE", "Release polygons", poly))
        self.addParameter(QgsProcessingParameterField("THICKNESS_FIELD", "Release thickness field (m)",
                                                      parentLayerParameterName="RELEASE", optional=True,
                                                      type=QgsProcessingParameterField.Numeric))
        self._number("THICKNESS", "Release thickness without a field (m)", 1.0, minimum=0.0)
        self._number("RU", "Pore-pressure ratio Ru at release (0: dry)", 0.0, minimum=0.0)
        self.addParameter(QgsProcessingParameterVectorLayer("SCREENS", "Screens (polygons)", poly, optional=True))
        self.addParameter(QgsProcessingParameterField("SCREEN_K_FIELD", "Screens' hydraulic conductivity field "
                                                      "(m/s)", parentLayerParameterName="SCREENS", optional=True))
        self.addParameter(QgsProcessingParameterVectorLayer("DAMS", "Dams and walls (lines; Z the crest)", line,
                                                            optional=True))
        self._number("DAM_HEIGHT", "Dam crest height above ground (m; empty: the lines' Z)", optional=True)
        self.addParameter(QgsProcessingParameterVectorLayer("INFLOW", "Inflow lines", line, optional=True))
        self._number("INFLOW_VOLUME", "Inflow volume (m³)", optional=True)
        self._number("INFLOW_PEAK", "Inflow peak discharge (m³/s)", optional=True)
        self.addParameter(QgsProcessingParameterVectorLayer("RESISTANCE", "Resistance areas (polygons)", poly,
                                                            optional=True))
        self._number("RESISTANCE_COEFFICIENT", "Resistance coefficient c_res (1/m)", 0.02, minimum=0.0)
        self.addParameter(QgsProcessingParameterVectorLayer("CHECKPOINTS", "Checkpoint lines", line, optional=True))
        self.addParameter(QgsProcessingParameterField("CHECKPOINT_NAME", "Checkpoint name field",
                                                      parentLayerParameterName="CHECKPOINTS", optional=True))
        self.addParameter(QgsProcessingParameterVectorLayer("PATH", "Path line (runout)", line, optional=True))
        self.addParameter(QgsProcessingParameterEnum("LAW", "Basal law", list(scenefile.LAWS), defaultValue=0))
        self._number("DENSITY", "Density (kg/m³)", 2000.0, minimum=0.0)
        self._number("FRICTION_ANGLE", "Friction angle (degrees; Voellmy, Coulomb, frictional)", 30.0)
        self._number("TURBULENCE", "Voellmy turbulence ξ (m/s²)", 400.0)
        self.addParameter(QgsProcessingParameterString("MATERIAL_KEYS", "Further [material] keys (key = value, "
                                                       "comma-separated)", optional=True))
        self._number("POROSITY", "Porosity (with pore pressure)", 0.4, minimum=0.0)
        self._number("CONDUCTIVITY", "Hydraulic conductivity of the debris (m/s, with pore pressure)", 1e-6)
        self._number("MODULUS", "Oedometer modulus (Pa, with pore pressure)", 5e7)
        _spacing_params(self)
        self.addParameter(QgsProcessingParameterString("SECTIONS", "Further scene sections (TOML)", multiLine=True,
                                                       optional=True))
        self.addParameter(QgsProcessingParameterBoolean("OVERWRITE", "Write into a folder that holds other files",
                                                        False))
        self._common_tail()
        self.addOutput(QgsProcessingOutputFile("SCENE", "Scene file written"))

    def processAlgorithm(self, parameters, context, feedback):
        out = Path(self._out(parameters, context))
        scene_path = out / "scene.toml"
        own = scene_path.is_file() and scenefile.is_plugin_scene(scene_path.read_text(encoding="utf-8"))
        foreign = out.is_dir() and any(out.iterdir()) and not own and not (out / ".debrisflow-output.json").exists()
        if foreign and not self.parameterAsBoolean(parameters, "OVERWRITE", context):
            raise QgsProcessingException(f"{out} holds other files: pick a new or empty folder, or tick 'Write into "
                                         "a folder that holds other files' (they are kept)")
        gpkg = out / scenefile.LAYERS_FILE
        theirs = [p.name for p in (scene_path, gpkg) if p.exists() and not own]
        if theirs:
            # the plugin writes these two itself: never over a file it did not write
            raise QgsProcessingException(f"{out} holds {' and '.join(theirs)}, which this plugin did not write: pick "
                                         "a new or empty folder")
        out.mkdir(parents=True, exist_ok=True)
        if gpkg.exists():
            gpkg.unlink()  # the plugin's own export of an earlier run (its scene.toml is the plugin's)
        layers, attrs = {}, {}
        for role, param in (("release", "RELEASE"), ("screens", "SCREENS"), ("dams", "DAMS"), ("inflow", "INFLOW"),
                            ("resistance", "RESISTANCE"), ("checkpoints", "CHECKPOINTS"), ("path", "PATH")):
            layer = self.parameterAsVectorLayer(parameters, param, context)
            if layer is None:
                continue
            _export(layer, gpkg, role, context)
            layers[role] = role
        ru = self.parameterAsDouble(parameters, "RU", context)
        if ru > 0:
            attrs["release"] = {"pore_pressure_ratio": ru}
        k_field = self.parameterAsString(parameters, "SCREEN_K_FIELD", context)
        if "screens" in layers and k_field:
            attrs["screens"] = {"permeability_attribute": k_field}
        if "dams" in layers:
            attrs["dams"] = {"height": self._opt_number(parameters, "DAM_HEIGHT", context)}
        if "inflow" in layers:
            attrs["inflow"] = {"volume": self._opt_number(parameters, "INFLOW_VOLUME", context),
                               "peak_discharge": self._opt_number(parameters, "INFLOW_PEAK", context)}
        if "resistance" in layers:
            attrs["resistance"] = {"coefficient": self.parameterAsDouble(parameters, "RESISTANCE_COEFFICIENT",
                                                                         context)}
        name_field = self.parameterAsString(parameters, "CHECKPOINT_NAME", context)
        if "checkpoints" in layers and name_field:
            attrs["checkpoints"] = {"name_attribute": name_field}
        law = scenefile.LAWS[self.parameterAsEnum(parameters, "LAW", context)]
        material = {"law": law, "density": self.parameterAsDouble(parameters, "DENSITY", context)}
        if law in ("voellmy", "coulomb", "frictional"):
            material["friction_angle"] = self.parameterAsDouble(parameters, "FRICTION_ANGLE", context)
        if law == "voellmy":
            material["turbulence"] = self.parameterAsDouble(parameters, "TURBULENCE", context)
        material.update(_keys(self.parameterAsString(parameters, "MATERIAL_KEYS", context)))
        pore = None
        if ru > 0 or "screens" in layers:
            material.setdefault("porosity", self.parameterAsDouble(parameters, "POROSITY", context))
            pore = {"hydraulic_conductivity": self.parameterAsDouble(parameters, "CONDUCTIVITY", context),
                    "oedometer_modulus": self.parameterAsDouble(parameters, "MODULUS", context)}
        dtm = self.parameterAsRasterLayer(parameters, "DTM", context)
        text = scenefile.layers_scene(
            _raster_file(dtm), layers, thickness_attribute=self.parameterAsString(parameters, "THICKNESS_FIELD",
                                                                                  context) or None,
            thickness=self.parameterAsDouble(parameters, "THICKNESS", context), material=material,
            pore_pressure=pore, attributes=attrs, node_spacing=self._opt_number(parameters, "NODE_SPACING", context),
            end_time=self._opt_number(parameters, "END_TIME", context), out_dir=".",
            title=f"{dtm.name()}: {self.parameterAsVectorLayer(parameters, 'RELEASE', context).name()}",
            extra=self.parameterAsString(parameters, "SECTIONS", context) or "")
        scene_path.write_text(text, encoding="utf-8")
        feedback.pushInfo(f"scene file written: {scene_path}")
        # the scene file and its layers are the plugin's, beside the run's own files: --overwrite lets the
        # command write next to them (it replaces only files it wrote itself)
        self.execute(["run", str(scene_path), "--out", str(out), "--overwrite", *self._extra(parameters, context)],
                     feedback)
        result = self._finish(out, parameters, context)
        result["SCENE"] = str(scene_path)
        return dict(result)


def _keys(text: str) -> dict:
    """``"a = 1, b = 2.5"`` as ``{"a": 1.0, "b": 2.5}`` (numbers; anything else kept as text)."""
    out = {}
    for part in (text or "").split(","):
        if "=" not in part:
            continue
        k, v = (s.strip() for s in part.split("=", 1))
        try:
            out[k] = float(v)
        except ValueError:
            out[k] = v.strip('"')
    return out


# ------------------------------------------------------------------------------------------------ zones
class Zones(_Command):
    NAME = "zones"
    LABEL = "Intensity classes and hazard zones"
    HELP = ("Classifies a run's maps (`debrisflow zones`): intensity classes by a class table (default: the Swiss "
            "federal debris-flow criteria), and with a return period the hazard levels. Writes the class rasters "
            "and zones.gpkg into the run's folder and opens the folder as a layer group.")

    def initAlgorithm(self, config=None):
        self.addParameter(QgsProcessingParameterFile("RUN", "Run output folder",
                                                     behavior=QgsProcessingParameterFile.Folder))
        self._number("RETURN_PERIOD", "Return period of the scenario (years; empty: intensity only)", optional=True)
        self.addParameter(QgsProcessingParameterFile("TABLE", "Class table (TOML; empty: the built-in)",
                                                     extension="toml", optional=True))
        self.addParameter(QgsProcessingParameterString("EXTRA", "Further command-line options", optional=True))
        self.addParameter(QgsProcessingParameterBoolean("LOAD", "Open the folder as a layer group", True))
        self.addOutput(QgsProcessingOutputFolder("OUTPUT_FOLDER", "Output folder"))

    def processAlgorithm(self, parameters, context, feedback):
        folder = self.parameterAsFile(parameters, "RUN", context)
        args = ["zones", folder]
        t = self._opt_number(parameters, "RETURN_PERIOD", context)
        if t is not None:
            args += ["--return-period", repr(t)]
        table = self.parameterAsFile(parameters, "TABLE", context)
        if table:
            args += ["--table", table]
        self.execute(args + self._extra(parameters, context), feedback)
        return self._finish(folder, parameters, context)


# ------------------------------------------------------------------------------------------------ studies
class Ensemble(_Command):
    NAME = "ensemble"
    LABEL = "Rank screen and dam placements (ensemble)"
    HELP = ("Runs `debrisflow ensemble`: the scene with screens generated at the stations given (m along its path "
            "line), alone and in combinations, each over the members of its uncertain parameters, and ranks them. "
            "Further options (dams, --param, --objective ...) go in 'Further command-line options'.")

    def initAlgorithm(self, config=None):
        _scene_param(self)
        self.addParameter(QgsProcessingParameterString("STATIONS", "Stations (m along the path, comma-separated; "
                                                       "empty: the scene's screens)", optional=True))
        self._number("SCREEN_LENGTH", "Screen length along the path (m)", 20.0, minimum=0.0)
        self._number("SCREEN_WIDTH", "Screen width across the path (m)", 30.0, minimum=0.0)
        self._number("MAX_SCREENS", "At most this many screens in a placement", 1, kind=INTEGER, minimum=1)
        self._number("MEMBERS", "Members per placement", 1, kind=INTEGER, minimum=1)
        self._common_tail("Output folder and store")

    def processAlgorithm(self, parameters, context, feedback):
        out = self._out(parameters, context)
        args = ["ensemble", self.parameterAsFile(parameters, "SCENE", context), "--out", out,
                "--screen-length", repr(self.parameterAsDouble(parameters, "SCREEN_LENGTH", context)),
                "--screen-width", repr(self.parameterAsDouble(parameters, "SCREEN_WIDTH", context)),
                "--max-screens", str(self.parameterAsInt(parameters, "MAX_SCREENS", context)),
                "--members", str(self.parameterAsInt(parameters, "MEMBERS", context))]
        stations = self.parameterAsString(parameters, "STATIONS", context)
        if stations:
            args += ["--stations", stations.replace(" ", "")]
        self.execute(args + self._extra(parameters, context), feedback)
        return self._finish(out, parameters, context)


class Optimise(_Command):
    NAME = "optimise"
    LABEL = "Optimise screen stations and lengths"
    HELP = ("Runs `debrisflow optimise`: screens placed between the stations given and of lengths in the range given, "
            "under a budget (total screen length times the cost per metre); a coarse screening, the best confirmed "
            "at the scene's spacing, and the Pareto front of cost against effect.")

    def initAlgorithm(self, config=None):
        _scene_param(self)
        self.addParameter(QgsProcessingParameterString("STATIONS", "Stations LO:HI (m along the path)", "950:1400"))
        self.addParameter(QgsProcessingParameterString("LENGTHS", "Screen lengths LO:HI (m)", "10:40"))
        self._number("MAX_SCREENS", "At most this many screens", 2, kind=INTEGER, minimum=1)
        self._number("BUDGET", "Budget (total screen length x cost per metre)", 40.0, minimum=0.0)
        self._number("SCREEN_WIDTH", "Screen width across the path (m)", 30.0, minimum=0.0)
        self._number("COARSE_RUNS", "Placements in the coarse design", 24, kind=INTEGER, minimum=1)
        self._number("CONFIRM", "Placements confirmed at the fine spacing", 4, kind=INTEGER, minimum=1)
        self._common_tail()

    def processAlgorithm(self, parameters, context, feedback):
        out = self._out(parameters, context)
        args = ["optimise", self.parameterAsFile(parameters, "SCENE", context), "--out", out,
                "--stations", self.parameterAsString(parameters, "STATIONS", context),
                "--lengths", self.parameterAsString(parameters, "LENGTHS", context),
                "--max-screens", str(self.parameterAsInt(parameters, "MAX_SCREENS", context)),
                "--budget", repr(self.parameterAsDouble(parameters, "BUDGET", context)),
                "--screen-width", repr(self.parameterAsDouble(parameters, "SCREEN_WIDTH", context)),
                "--coarse-runs", str(self.parameterAsInt(parameters, "COARSE_RUNS", context)),
                "--confirm", str(self.parameterAsInt(parameters, "CONFIRM", context))]
        self.execute(args + self._extra(parameters, context), feedback)
        return self._finish(out, parameters, context)


class Fit(_Command):
    NAME = "fit"
    LABEL = "Fit scene keys to an observed event"
    HELP = ("Runs `debrisflow fit`: the scene keys given (e.g. friction_angle=20:36, one per line) fitted to the "
            "observed event's footprint (polygons of the affected area) over many runs.")

    def initAlgorithm(self, config=None):
        _scene_param(self)
        self.addParameter(QgsProcessingParameterVectorLayer("OBSERVED", "Observed affected area (polygons)",
                                                            [QgsProcessing.TypeVectorPolygon]))
        self.addParameter(QgsProcessingParameterString("PARAMS", "Keys and ranges (KEY=LO:HI, one per line)",
                                                       "friction_angle=20:36", multiLine=True))
        self._number("RUNS", "Runs per round", 16, kind=INTEGER, minimum=1)
        _spacing_params(self)
        self._common_tail()

    def processAlgorithm(self, parameters, context, feedback):
        out = Path(self._out(parameters, context))
        out.parent.mkdir(parents=True, exist_ok=True)
        observed = out.parent / f"{out.name}-observed.gpkg"
        k = 1
        while observed.exists():  # an earlier export, or a file of the user's: kept either way
            k += 1
            observed = out.parent / f"{out.name}-observed-{k}.gpkg"
        _export(self.parameterAsVectorLayer(parameters, "OBSERVED", context), observed, "observed", context)
        args = ["fit", self.parameterAsFile(parameters, "SCENE", context), "--out", str(out),
                "--observed", f"{observed}:observed", "--runs", str(self.parameterAsInt(parameters, "RUNS", context))]
        for line in self.parameterAsString(parameters, "PARAMS", context).replace(";", "\n").splitlines():
            if line.strip():
                args += ["--param", line.strip()]
        args += _spacing_args(self, parameters, context)
        self.execute(args + self._extra(parameters, context), feedback)
        return self._finish(out, parameters, context)


class Convergence(_Command):
    NAME = "convergence"
    LABEL = "Convergence with the node spacing"
    HELP = ("Runs `debrisflow run --convergence`: the scene at the node spacings s, s√2 (and 2s), each level's "
            "outputs, the difference maps and an error estimate (docs/convergence.md).")

    def initAlgorithm(self, config=None):
        _scene_param(self)
        self.addParameter(QgsProcessingParameterEnum("LEVELS", "Node spacings", ["2 (s, s√2)", "3 (s, s√2, 2s)"],
                                                     defaultValue=1))
        _spacing_params(self)
        self._common_tail()

    def processAlgorithm(self, parameters, context, feedback):
        out = self._out(parameters, context)
        levels = 2 + self.parameterAsEnum(parameters, "LEVELS", context)
        args = ["run", self.parameterAsFile(parameters, "SCENE", context), "--convergence", "--levels", str(levels),
                "--out", out, *_spacing_args(self, parameters, context)]
        self.execute(args + self._extra(parameters, context), feedback)
        return self._finish(out, parameters, context)


ALGORITHMS = (RunScene, RunLayers, Zones, Ensemble, Optimise, Fit, Convergence)

__all__ = ["ALGORITHMS"]
