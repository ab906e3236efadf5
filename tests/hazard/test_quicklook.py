"""quicklook.png is a map: built from a small real run (release, erodible bed, a named screen, checkpoints, path)
and checked on its artists — legend, colour bar extend and maximum, scale bar, north arrow, CRS, screen names."""

from __future__ import annotations

import hazard_scenes as hs
import numpy as np
import pytest

from hazard import Scene, run_scene
from hazard.pipeline import mapstyle as ms
from hazard.pipeline.quicklook import quicklook, quicklook_figure

SCENE = hs.saturated_scene(screens=True, sections="""[erosion]
path = "layers.gpkg"
layer = "erosion"
depth = 0.2
rate = 0.01
""").replace(
    "end_time = 25.0", "end_time = 15.0")


@pytest.fixture(scope="module")
def result(tmp_path_factory):
    folder = tmp_path_factory.mktemp("quicklook")
    path = hs.write_scene(folder, SCENE)
    bed = hs.release_gdf()
    bed["geometry"] = [hs.box(60.0, 150.0, 40.0, 110.0)]
    bed.to_file(folder / "layers.gpkg", layer="erosion")
    return run_scene(Scene.from_toml(path))


def _texts(fig) -> list[str]:
    from matplotlib.text import Text

    return [t.get_text() for t in fig.findobj(Text)]


def test_quicklook_is_a_map(result):
    fig = quicklook_figure(result)
    ax = fig.axes[0]
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["release", "erodible bed", "screen", "checkpoint line", "path"]
    texts = _texts(fig)
    assert "EPSG:32632" in texts
    assert "N" in texts
    # the view spans a few hundred metres: a round scale bar of 50 or 100 m
    bar = [t.get_text() for t in ax.texts if t.get_gid() == "scale_bar"]
    assert len(bar) == 1 and bar[0] in ("50 m", "100 m")
    width = abs(np.diff(ax.get_xlim())[0])
    assert 0.1 * width <= float(bar[0].split()[0]) <= 0.2 * width
    assert [t.get_text() for t in ax.texts if t.get_gid() == "screen_name"] == ["s1"]
    assert [t.get_text() for t in ax.texts if t.get_gid() == "checkpoint_name"] == ["upper", "lower"]


def test_colour_bar_says_where_it_is_clipped(result):
    fig = quicklook_figure(result)
    h = result.maps.max_flow_height.values
    h = h[np.nan_to_num(h) >= result.prepared.scene.run.arrival_threshold]
    top, peak = np.percentile(h, 99), h.max()
    assert peak > top  # a real flow has its spikes
    cbar = fig.axes[1]
    label = cbar.get_ylabel()
    assert label == f"max flow height (m)\nscale to {top:.3g} m (99th pct.), max {peak:.3g} m"
    colorbar = fig.axes[0].images[1].colorbar
    assert colorbar.extend == "max"
    assert colorbar.norm.vmax == pytest.approx(top)


def test_quicklook_png_is_written(result, tmp_path):
    quicklook(result, tmp_path / "q.png")
    assert (tmp_path / "q.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert (tmp_path / "q.png").stat().st_size > 20_000


def test_clipped_scale_marks_only_what_it_leaves_out():
    flat = ms.clipped_scale(np.full(100, 2.0))
    assert flat.extend == "neither" and not flat.clipped and flat.vmax == 2.0
    spike = ms.clipped_scale(np.r_[np.linspace(0.0, 1.0, 999), 13.2])
    assert spike.extend == "max" and spike.data_max == 13.2 and spike.vmax < 1.1 and spike.percentile == 99.0
    below = ms.clipped_scale(np.array([-0.5, 1.0, 2.0]), percentile=100.0)
    assert below.extend == "min"
    assert ms.clipped_scale(np.array([np.nan])).extend == "neither"
    diff = ms.symmetric_scale(np.array([-3.0, 1.0]), percentile=100.0)
    assert (diff.vmin, diff.vmax, diff.extend) == (-3.0, 3.0, "neither")
    diff = ms.symmetric_scale(np.r_[np.linspace(-0.5, 1.0, 999), 6.1])
    assert diff.vmax == -diff.vmin < 1.1 and diff.extend == "max"


def test_colour_bar_labels_state_the_clipped_extremes():
    from matplotlib.figure import Figure

    fig = Figure()
    ax = fig.add_subplot()
    values = np.r_[np.linspace(0.0, 1000.0, 999), 2240.0]
    scale = ms.clipped_scale(values)
    cbar = ms.colorbar(fig, ax.imshow(values.reshape(10, 100), **scale.imshow()), ax, "pressure (kPa)", scale,
                       unit="kPa")
    assert cbar.extend == "max"
    assert cbar.ax.get_ylabel() == f"pressure (kPa)\nscale to {scale.vmax:,.0f} kPa (99th pct.), max 2,240 kPa"
    diff = np.r_[np.linspace(-1.0, 1.0, 999), -5.9, 6.1]
    scale = ms.symmetric_scale(diff)
    cbar = ms.colorbar(fig, ax.imshow(diff[:1000].reshape(10, 100), **scale.imshow()), ax, "change (m)", scale,
                       unit="m")
    assert cbar.extend == "both"
    assert cbar.ax.get_ylabel() == f"change (m)\nscale ±{scale.vmax:.3g} m (99th pct.), range -5.9 to 6.1 m"


def test_scale_bar_lengths_are_round():
    assert ms.nice_length(1000.0) == 200.0
    assert ms.nice_length(740.0) == 100.0
    assert ms.nice_length(3000.0) == 500.0
    assert ms.nice_length(12_000.0) == 2000.0
    assert ms.format_length(2000.0) == "2 km" and ms.format_length(50.0) == "50 m"
