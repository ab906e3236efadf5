"""Run the plugin's algorithms in a real, headless QGIS — run by QGIS's own Python (``/usr/bin/python3``), not the
test's: ``python3 qgis_driver.py CASE.json``. The case names the plugins folder the plugin was installed into
(``debrisflow qgis-install --profile``), the command the provider runs, the algorithm and its parameters; the
driver prints one JSON line: the algorithm's results or its error, and every layer of the project (name, valid,
renderer, CRS), and with ``render`` the map of the loaded group drawn to a PNG.

It initialises QGIS as a standalone script does (``QgsApplication([], False)``, ``Processing.initialize()``) and
starts the plugin as QGIS starts an enabled one (``qgis.utils.loadPlugin``, ``startPlugin``: its ``classFactory``
and ``initGui``, which registers the provider)."""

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


def layout(project, path, title, dpi=110):
    """The loaded group as a page: the maximum flow height (left) and the hazard levels (right), each with the
    measures over the DTM's hillshade, and the legend of both, exported to ``path`` (PNG) — what QGIS shows after
    a run and its zones, drawn without a screen."""
    from qgis.core import (QgsLayerTree, QgsLayout, QgsLayoutExporter, QgsLayoutItemLabel, QgsLayoutItemLegend,
                           QgsLayoutItemMap, QgsLayoutItemScaleBar, QgsLayoutPoint, QgsLayoutSize, QgsRectangle,
                           QgsUnitTypes)
    from qgis.PyQt.QtGui import QFont

    group = project.layerTreeRoot().children()[0]
    by_name = {n.layer().name(): n.layer() for n in group.findLayers()}
    measures = [lyr for name, lyr in by_name.items() if name.startswith("measures:")]
    base = [by_name["DTM hillshade"]]
    panels = [("maximum flow height", [*measures, by_name["max_flow_height"], *base]),
              ("hazard level, 100-year scenario", [*measures, by_name["hazard_level"], *base])]
    extent = QgsRectangle()
    from qgis.core import QgsBilinearRasterResampler

    for lyr in by_name.values():  # smooth rasters when the page's map zooms in past their cells
        if hasattr(lyr, "resampleFilter"):
            lyr.resampleFilter().setZoomedInResampler(QgsBilinearRasterResampler())
    for lyr in (by_name["zones: hazard"], *measures):  # what the flow reached, and the measures
        extent.combineExtentWith(lyr.extent())
    extent.scale(1.15)
    page = QgsLayout(project)
    page.initializeDefaults()
    mm = QgsUnitTypes.LayoutMillimeters
    width = 100.0
    height = width * extent.height() / extent.width()
    if height > 150:
        width, height = width * 150 / height, 150.0
    page.pageCollection().page(0).setPageSize(QgsLayoutSize(2 * width + 105, height + 24, mm))
    for i, (label, layers) in enumerate(panels):
        m = QgsLayoutItemMap(page)
        m.attemptMove(QgsLayoutPoint(5 + i * (width + 5), 18, mm))
        m.attemptResize(QgsLayoutSize(width, height, mm))
        m.setLayers(layers)
        m.setKeepLayerSet(True)
        m.setExtent(extent)
        m.setFrameEnabled(True)
        page.addLayoutItem(m)
        text = QgsLayoutItemLabel(page)
        text.setText(label)
        text.setFont(QFont("DejaVu Sans", 10))
        text.attemptMove(QgsLayoutPoint(5 + i * (width + 5), 11, mm))
        text.attemptResize(QgsLayoutSize(width, 6, mm))
        page.addLayoutItem(text)
        if i == 0:
            bar = QgsLayoutItemScaleBar(page)
            bar.setStyle("Single Box")
            bar.setLinkedMap(m)
            bar.applyDefaultSize()
            bar.setNumberOfSegmentsLeft(0)
            bar.setNumberOfSegments(2)
            bar.setUnitsPerSegment(max(50.0, round(extent.width() / 4 / 50) * 50))
            bar.update()
            bar.attemptMove(QgsLayoutPoint(8, 18 + height - 12, mm))
            page.addLayoutItem(bar)
    heading = QgsLayoutItemLabel(page)
    heading.setText(title)
    heading.setFont(QFont("DejaVu Sans", 12))
    heading.attemptMove(QgsLayoutPoint(5, 3, mm))
    heading.attemptResize(QgsLayoutSize(2 * width + 95, 8, mm))
    page.addLayoutItem(heading)
    legend = QgsLayoutItemLegend(page)
    legend.setTitle(group.name())
    legend.setAutoUpdateModel(False)
    tree = QgsLayerTree()
    for lyr in [*measures, by_name["max_flow_height"], by_name["hazard_level"]]:
        tree.addLayer(lyr)
    legend.model().setRootGroup(tree)
    from qgis.core import QgsMapLayerLegendUtils

    # the rasters' first legend line is the band's long description: a short one instead
    for node, text in ((tree.findLayer(by_name["max_flow_height"]), "metres"),
                       (tree.findLayer(by_name["hazard_level"]), "Swiss debris-flow criteria")):
        QgsMapLayerLegendUtils.setLegendNodeUserLabel(node, 0, text)
        legend.model().refreshLayerLegend(node)
    legend.attemptMove(QgsLayoutPoint(15 + 2 * width, 18, mm))
    page.addLayoutItem(legend)
    settings = QgsLayoutExporter.ImageExportSettings()
    settings.dpi = dpi
    QgsLayoutExporter(page).exportToImage(str(path), settings)
    return tree  # the legend's tree must outlive the export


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
    import qgis.utils

    # as QGIS starts an enabled plugin: import the package, classFactory(iface), initGui (no iface headless)
    started = qgis.utils.loadPlugin("debrisflow_qgis") and qgis.utils.startPlugin("debrisflow_qgis")
    from debrisflow_qgis.settings import COMMAND_SETTING

    provider = QgsApplication.processingRegistry().providerById("debrisflow")
    # set as the options dialog stores it, without its check that the file exists: a command named once and
    # since removed (an environment deleted) is what the provider must report
    ProcessingConfig.settings[COMMAND_SETTING].value = case.get("command", "")
    out = {"started": bool(started), "algorithms": sorted(a.id() for a in provider.algorithms())}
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
    if case.get("layout") and out["layers"]:
        layout(project, case["layout"], case.get("title", ""))
    if case.get("unload"):
        # the plugin's own unload, as qgis.utils.unloadPlugin calls it (whose module bookkeeping needs the GUI's
        # import hook)
        qgis.utils.plugins["debrisflow_qgis"].unload()
        out["provider_after_unload"] = QgsApplication.processingRegistry().providerById("debrisflow") is not None
    print("DRIVER-RESULT " + json.dumps(out))
    sys.stdout.flush()
    app.exitQgis()


if __name__ == "__main__":
    main(sys.argv[1])
