"""Run the plugin's algorithms in a real, headless QGIS — run by QGIS's own Python (``/usr/bin/python3``), not the
test's: ``python3 qgis_driver.py CASE.json``. The case names the plugins folder the plugin was installed into
(``debrisflow qgis-install --profile``), the command the provider runs, the algorithm and its parameters; the
driver prints one JSON line: the algorithm's results or its error, and every layer of the project (name, valid,
renderer, CRS), and with ``render`` the map of the loaded group drawn to a PNG.

It initialises QGIS as a standalone script does (``QgsApplication([], False)``, ``Processing.initialize()``) and
registers the provider the way the plugin's ``initProcessing`` does."""

import json
import sys
import threading
import time
from pathlib import Path


def layers_of(project):
    out = []
    for node in project.layerTreeRoot().findLayers():
        lyr = node.layer()
        renderer = lyr.renderer()
        info = {"name": lyr.name(), "valid": lyr.isValid(), "crs": lyr.crs().authid(),
                "renderer": renderer.type() if renderer is not None else None,
                "shown": node.isVisible(), "group": node.parent().name(), "source": lyr.source()}
        if renderer is not None and renderer.type() == "singlebandpseudocolor":
            items = renderer.shader().rasterShaderFunction().colorRampItemList()
            info["ramp"] = [[i.value, i.color.name(), i.label] for i in items]
        elif renderer is not None and renderer.type() == "paletted":
            info["classes"] = [[c.value, c.color.name(), c.label] for c in renderer.classes()]
        elif renderer is not None and renderer.type() == "categorizedSymbol":
            info["classes"] = [[c.value(), c.symbol().color().name(), c.label()] for c in renderer.categories()]
        elif renderer is not None and renderer.type() == "singleSymbol":
            info["colour"] = renderer.symbol().color().name()
        out.append(info)
    return out


def render(project, path, size=(1200, 900)):
    """Draw the visible layers of the first group to ``path`` (PNG), zoomed to what the flow reached."""
    from qgis.core import QgsMapRendererParallelJob, QgsMapSettings, QgsRectangle
    from qgis.PyQt.QtCore import QSize
    from qgis.PyQt.QtGui import QColor

    group = project.layerTreeRoot().children()[0]
    layers = [n.layer() for n in group.findLayers() if n.isVisible()]
    settings = QgsMapSettings()
    settings.setLayers(layers)
    settings.setDestinationCrs(layers[0].crs())
    settings.setOutputSize(QSize(*size))
    settings.setBackgroundColor(QColor("white"))
    extent = QgsRectangle()
    for lyr in layers:
        if lyr.name() in ("max_flow_height", "measures: screens", "measures: checkpoints"):
            extent.combineExtentWith(lyr.extent())
    extent.scale(1.15)
    settings.setExtent(extent)
    job = QgsMapRendererParallelJob(settings)
    job.start()
    job.waitForFinished()
    job.renderedImage().save(str(path), "PNG")


def main(case_file):
    case = json.loads(Path(case_file).read_text())
    sys.path.insert(0, case["plugins"])
    sys.path.append("/usr/share/qgis/python/plugins")
    from qgis.core import QgsApplication, QgsProcessingFeedback, QgsProject

    app = QgsApplication([], False)
    app.initQgis()
    from processing.core.Processing import Processing
    from processing.core.ProcessingConfig import ProcessingConfig

    Processing.initialize()
    import processing
    from debrisflow_qgis.provider import COMMAND_SETTING, DebrisflowProvider

    provider = DebrisflowProvider()
    QgsApplication.processingRegistry().addProvider(provider)
    ProcessingConfig.setSettingValue(COMMAND_SETTING, case.get("command", ""))
    out = {"algorithms": sorted(a.id() for a in provider.algorithms())}
    project = QgsProject.instance()
    for uri in case.get("open", []):
        from qgis.core import QgsRasterLayer, QgsVectorLayer

        lyr = QgsRasterLayer(uri, Path(uri).stem) if uri.endswith(".tif") else QgsVectorLayer(uri, uri, "ogr")
        out.setdefault("opened", []).append({"uri": uri, "valid": lyr.isValid(), "crs": lyr.crs().authid()})
    feedback = QgsProcessingFeedback()
    progress = []
    feedback.progressChanged.connect(lambda p: progress.append(p))
    if case.get("cancel_after") is not None:
        # Cancel as the dialog's button does, from another thread, once the run is under way
        def cancel():
            deadline = time.time() + 600
            while time.time() < deadline and not any(p >= case["cancel_after"] for p in progress):
                time.sleep(0.05)
            feedback.cancel()
        threading.Thread(target=cancel, daemon=True).start()
    t0 = time.perf_counter()
    if case.get("algorithm"):
        try:
            results = processing.run(case["algorithm"], case["parameters"], feedback=feedback)
            out["results"] = {k: str(v) for k, v in results.items()}
        except Exception as exc:  # the algorithm's error, as the dialog shows it
            out["error"] = str(exc)
            out["error_type"] = type(exc).__name__
    out["seconds"] = time.perf_counter() - t0
    out["progress"] = [progress[0], progress[-1], len(progress)] if progress else []
    out["layers"] = layers_of(project)
    if case.get("render") and out["layers"]:
        render(project, case["render"])
    print("DRIVER-RESULT " + json.dumps(out))
    sys.stdout.flush()
    app.exitQgis()


if __name__ == "__main__":
    main(sys.argv[1])
