"""The viewer layouts: what the episode and trial blueprints ask the viewer to show, checked on their content
(everywhere), and the default episode's recording opened in a real browser (where Chromium is installed)."""

from __future__ import annotations

import math
import shutil

import mujoco
import numpy as np
import pytest
import rerun.blueprint as rrb

from low_layer.model import load_model
from sims.episode.loop import EpisodeConfig, run_episode
from sims.recording.blueprint import ARM_EYE, ARM_TARGET, blueprint
from sims.recording.metadoc import metadata_markdown
from sims.recording.recorder import EpisodeRecorder
from sims.recording.screenshot import arm_fraction, browser, screenshot

NO_BROWSER = "needs Chromium ('chromium' on PATH: apt-get install chromium) and the rerun CLI on PATH"
pytestmark = [pytest.mark.filterwarnings("ignore::ResourceWarning")]


def _views(container) -> list:
    out = []
    for item in container.contents:
        out += _views(item) if hasattr(item, "contents") and not hasattr(item, "properties") else [item]
    return out


def _pylist(batch) -> list:
    return batch.as_arrow_array().to_pylist()


def _series(bp: rrb.Blueprint) -> list[rrb.TimeSeriesView]:
    return [v for v in _views(bp.root_container) if isinstance(v, rrb.TimeSeriesView)]


def test_every_episode_plot_spans_the_whole_recording():
    views = _series(blueprint())
    assert len(views) == 6
    for v in views:
        ranges = _pylist(v.properties["VisibleTimeRanges"].ranges)
        assert {r["timeline"] for r in ranges} == {"sim_time", "block"}, v.name
        # both ends unbounded (the infinite boundary); a following window has numbers here
        assert all(r["range"] == {"start": None, "end": None} for r in ranges), (v.name, ranges)
        assert _pylist(v.properties["TimeAxis"].view_range) == [{"start": None, "end": None}], v.name


def test_episode_legends_sit_in_a_top_corner_above_the_bounded_data():
    bounded = {
        "joint angles (rad)": 1.6,
        "fatigue MA / MR / MF": 1.0,
        "CaMDP: rewards r0, rs, r1": 1.0,
        "CaMDP: next state, actions": 4.0,
    }  # fmt: skip  (largest value in a default episode)
    for v in _series(blueprint()):
        legend = v.properties["PlotLegend"]
        assert _pylist(legend.visible) == [True]
        assert _pylist(legend.corner) == [rrb.Corner2D.RightTop.value], v.name
        if str(v.name) in bounded:
            ((lo, hi),) = _pylist(v.properties["ScalarAxis"].range)
            top = bounded[str(v.name)]
            assert lo < 0 <= top < hi and (hi - top) / (hi - lo) >= 0.4, f"{v.name}: no room above the data"


def test_episode_3d_view_is_framed_on_the_arm():
    (view,) = [v for v in _views(blueprint().root_container) if isinstance(v, rrb.Spatial3DView)]
    eye = view.properties["EyeControls3D"]
    assert np.allclose(_pylist(eye.position)[0], ARM_EYE) and np.allclose(_pylist(eye.look_target)[0], ARM_TARGET)
    # the arm at its home pose, every geom but the floor, seen from the eye
    model = load_model()
    data = mujoco.MjData(model)
    mujoco.mj_resetDataKeyframe(model, data, 0)
    mujoco.mj_forward(model, data)
    pts = np.array([data.geom_xpos[g] for g in range(model.ngeom) if model.geom_type[g] != mujoco.mjtGeom.mjGEOM_PLANE])
    eye_p, target = np.array(ARM_EYE), np.array(ARM_TARGET)
    forward = (target - eye_p) / np.linalg.norm(target - eye_p)
    up = np.array([0.0, 0.0, 1.0]) - forward[2] * forward
    up /= np.linalg.norm(up)
    right = np.cross(forward, up)
    rel = pts - eye_p
    depth = rel @ forward
    assert np.all(depth > 0), "the arm is behind the eye"
    vertical = np.degrees(np.arctan2(rel @ up, depth))
    horizontal = np.degrees(np.arctan2(rel @ right, depth))
    # all of it inside a 60-degree view, and spanning a good part of it (it spanned about 10 degrees from 1.9 m)
    assert np.abs(vertical).max() < 30 and np.abs(horizontal).max() < 40
    assert vertical.max() - vertical.min() > 20, "the arm would be a small object in the view"
    assert math.dist(ARM_EYE, ARM_TARGET) < 1.0


def test_metadata_is_markdown_tables_not_json():
    meta = {"episode": 0, "seed": 3, "patient": "moderate", "patient_params": {"strength": [0.5, 0.6], "fatigue":
            {"F": 0.01}}, "labels": {"A0": ["active", "passive"]}, "probe": None, "note": "a|b"}  # fmt: skip
    text = metadata_markdown(meta)
    assert text.startswith("# CaMDP rehabilitation episode") and "```" not in text and "{" not in text
    assert "| `seed` | 3 |" in text and "| `strength` | 0.5, 0.6 |" in text and "| `fatigue.F` | 0.01 |" in text
    assert "## Patient parameters" in text and "| `A0` | active, passive |" in text and "a\\|b" in text


def test_the_episode_recording_logs_its_metadata_as_markdown(tmp_path):
    path = tmp_path / "meta.rrd"
    with EpisodeRecorder(path, recording_id="meta-test", metadata={"seed": 7, "versions": {"numpy": "2"}}):
        pass
    from rerun.chunk import RrdReader

    table = RrdReader(path).stream().collect().reader(index=None, contents="/meta").to_pandas()
    text = str(np.asarray(table["/meta:TextDocument:text"].iloc[0])[0])
    media = str(np.asarray(table["/meta:TextDocument:media_type"].iloc[0])[0])
    assert media == "text/markdown" and "| `seed` | 7 |" in text and "## Versions" in text


@pytest.mark.slow
@pytest.mark.skipif(browser() is None or shutil.which("rerun") is None, reason=NO_BROWSER)
def test_default_episode_opens_in_a_real_browser_on_the_arm(tmp_path):
    path = tmp_path / "episode.rrd"
    run_episode(EpisodeConfig(), recording=path)
    shot = screenshot(path, timeout=180.0, every=1.0, want=0.06)
    (tmp_path / "viewer.png").write_bytes(shot.png)
    assert shot.arm_fraction >= 0.06, (
        f"the 3D view is empty or the arm is small: {shot.arm_fraction:.1%} of it drawn after {shot.seconds:.0f} s "
        f"(screenshot {tmp_path / 'viewer.png'})"
    )
    assert arm_fraction(shot.png) == shot.arm_fraction


def test_each_block_trace_ends_in_a_break_so_rests_are_not_drawn_as_lines(tmp_path):
    from types import SimpleNamespace

    from rerun.chunk import RrdReader

    path = tmp_path / "gaps.rrd"
    n = 50
    time = np.arange(n) * 0.01
    trace = SimpleNamespace(time=time, q=np.ones((n, 2)), q_ref=np.ones((n, 2)), fatigue=np.zeros((n, 2, 3)),
                            assistance=np.zeros(n))  # fmt: skip
    with EpisodeRecorder(path, recording_id="gaps", metadata={}, series_rate=None) as rec:
        rec.log_trace(trace, 0.0)
        rec.log_trace(trace, 100.0)  # the next block, after a rest
    table = RrdReader(path).stream().collect().reader(index="sim_time", contents="/plots/joints/q").to_pandas()
    values = [np.asarray(v, float) for v in table["/plots/joints/q:Scalars:scalars"].dropna()]
    gaps = [i for i, v in enumerate(values) if np.isnan(v).all()]
    assert len(values) == 2 * (n + 1) and gaps == [n, 2 * n + 1]  # one break right after each block
