"""Plots render to PNG from synthetic series, with and without tether data."""

from __future__ import annotations

import numpy as np
import pytest

from tethered_net_sim.plots import plot_deployment, plot_perimeter_tension

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def synthetic(n: int = 50, tethers: int = 1, perimeter: str = "ABCDE") -> dict[str, np.ndarray]:
    t_s = np.linspace(0.0, 10.0, n)
    series = {
        "t_s": t_s,
        "area_ratio": 1.0 - np.exp(-t_s),
        "distance_m": 2.5 * t_s,
    }
    for k in range(tethers):
        series[f"tether{k}_length_m"] = 0.5 + 2.0 * t_s
        series[f"tether{k}_rate_m_s"] = np.full(n, 2.0)
        series[f"tether{k}_max_tension_n"] = np.abs(np.sin(t_s))
    for p in perimeter:
        series[f"perimeter_tension_{p}_n"] = np.abs(np.cos(t_s + ord(p)))
    return series


def assert_png(path):
    assert path.is_file()
    data = path.read_bytes()
    assert len(data) > len(PNG_MAGIC)
    assert data.startswith(PNG_MAGIC)


def test_deployment_plot(tmp_path):
    series = {"double": synthetic(tethers=2), "center": synthetic(tethers=1), "none": synthetic(tethers=0)}
    out = plot_deployment(series, tmp_path / "deployment.png", title="Deployment")
    assert out == tmp_path / "deployment.png"
    assert_png(out)


def _capture_figures(monkeypatch) -> list:
    """The figures the plot functions save, kept for their data."""
    import tethered_net_sim.plots as plots

    saved = []
    save = plots._save

    def keep(fig, path):
        saved.append(fig)
        return save(fig, path)
    monkeypatch.setattr(plots, "_save", keep)
    return saved


def test_deployment_plot_draws_each_series_in_its_panel(tmp_path, monkeypatch):
    """Fig 3.2's layout, checked on the data drawn, not only that a PNG came out: (a) rate,
    (c) tension and (d) length of tether 0 against time, (b) area against distance, one
    line per series with its name; the untethered series only in (b)."""
    saved = _capture_figures(monkeypatch)
    series = {"double": synthetic(tethers=2), "none": synthetic(tethers=0)}
    series["double"]["tether0_rate_m_s"] = np.linspace(0.0, 3.0, 50)   # tell them apart
    plot_deployment(series, tmp_path / "deployment.png")
    (fig,) = saved
    (ax_rate, ax_area), (ax_tension, ax_length) = np.reshape(fig.axes, (2, 2))

    def line(ax, label):
        (found,) = [ln for ln in ax.get_lines() if ln.get_label() == label]
        return found.get_xdata(), found.get_ydata()

    d, n = series["double"], series["none"]
    for ax, key in ((ax_rate, "tether0_rate_m_s"), (ax_tension, "tether0_max_tension_n"),
                    (ax_length, "tether0_length_m")):
        x, y = line(ax, "double")
        assert np.array_equal(x, d["t_s"]) and np.array_equal(y, d[key])
        assert [ln.get_label() for ln in ax.get_lines()] == ["double"]
    for name, arrays in (("double", d), ("none", n)):
        x, y = line(ax_area, name)
        assert np.array_equal(x, arrays["distance_m"]) and np.array_equal(y, arrays["area_ratio"])
    threshold = [ln for ln in ax_area.get_lines() if ln.get_label() == "threshold"]
    assert len(threshold) == 1 and set(threshold[0].get_ydata()) == {0.8}


def test_deployment_plot_without_any_tether(tmp_path):
    assert_png(plot_deployment({"none": synthetic(tethers=0)}, tmp_path / "sub" / "none.png"))


def test_perimeter_tension_plot(tmp_path, monkeypatch):
    """Fig 3.3: one panel per series, titled with its name, a line per point it has, with
    that point's tension against time."""
    saved = _capture_figures(monkeypatch)
    series = {"double": synthetic(), "single": synthetic(perimeter="ACE"),
              "none": synthetic(perimeter="")}
    assert_png(plot_perimeter_tension(series, tmp_path / "perimeter.png"))
    (fig,) = saved
    assert [ax.get_title(loc="left") for ax in fig.axes] == list(series)
    for ax, (name, arrays) in zip(fig.axes, series.items()):
        points = [k.split("_")[2] for k in arrays if k.startswith("perimeter_tension_")]
        assert [ln.get_label() for ln in ax.get_lines()] == [f"point {p}" for p in points]
        for ln, p in zip(ax.get_lines(), points):
            assert np.array_equal(ln.get_xdata(), arrays["t_s"])
            assert np.array_equal(ln.get_ydata(), arrays[f"perimeter_tension_{p}_n"])


def test_malformed_series_names_the_series(tmp_path):
    bad = synthetic()
    bad["area_ratio"] = bad["area_ratio"][:-1]
    with pytest.raises(ValueError, match="'bad'"):
        plot_deployment({"bad": bad}, tmp_path / "x.png")
    bad = synthetic()
    del bad["distance_m"]
    with pytest.raises(ValueError, match="missing distance_m"):
        plot_deployment({"bad": bad}, tmp_path / "x.png")


def capture_series(n: int = 40, drop_m: float = 0.0) -> dict[str, np.ndarray]:
    t_s = np.linspace(0.0, 60.0, n)
    return {"time_s": t_s, "winch_rate_rad_s": np.sin(t_s), "tether_length_max_m": 80.0 - t_s,
            "winch_torque_n_m": np.abs(np.cos(t_s)), "chaser_z_m": -drop_m * t_s / 60.0,
            "mouth_area_ratio": np.exp(-t_s / 20.0), "closing": (t_s >= 24.0).astype(float),
            "perimeter_far_side_min_m": 2.0 - t_s / 10.0}


def test_capture_comparison_plot_overlays_the_scenarios(tmp_path):
    from tethered_net_sim.capture_plots import plot_capture_comparison

    out = plot_capture_comparison({"pd": capture_series(), "gain_scheduled": capture_series(
        drop_m=7.7)}, tmp_path / "capture_all.png")
    assert out == tmp_path / "capture_all.png"
    assert_png(out)


def test_capture_comparison_plot_names_the_series_that_lacks_a_column(tmp_path):
    from tethered_net_sim.capture_plots import plot_capture_comparison

    bad = capture_series()
    del bad["winch_torque_n_m"]
    with pytest.raises(ValueError, match="'old_bag': missing winch_torque_n_m"):
        plot_capture_comparison({"pd": capture_series(), "old_bag": bad}, tmp_path / "x.png")


def test_section_coordinates_measure_up_as_the_closure_criterion_does():
    """Up in the section views is minus `far_side_heights_m`, so the grey centre plane of the
    picture is the plane the closure criterion checks; across and along are square to it."""
    from tethered_net_sim.capture_criteria import far_side_heights_m
    from tethered_net_sim.capture_plots import section_coordinates

    rng = np.random.default_rng(3)
    target = np.array([1.1, -0.65, -23.95])
    chaser = np.array([0.2, 0.1, 0.5])
    yaw = np.radians(59.4208)
    rot = np.array([[np.cos(yaw), -np.sin(yaw), 0.0], [np.sin(yaw), np.cos(yaw), 0.0],
                    [0.0, 0.0, 1.0]])
    body_axis = np.array([0.0, 1.0, 0.0])
    points = target + rng.normal(scale=8.0, size=(50, 3))
    across, along, up = section_coordinates(points, target, rot, chaser, body_axis)
    np.testing.assert_allclose(up, -far_side_heights_m(points, target, chaser), atol=1e-12)
    np.testing.assert_allclose(across ** 2 + along ** 2 + up ** 2,
                               ((points - target) ** 2).sum(axis=1), rtol=1e-12)
    # a point one metre along the stage's axis from its centre is at along = 1 (the axis is
    # square to the nearly vertical chaser-target line only nearly, hence the tolerance)
    a, b, c = section_coordinates(target + rot @ body_axis, target, rot, chaser, body_axis)
    assert abs(b - 1.0) < 0.01 and abs(a) < 1e-12 and abs(c) < 0.1


def test_main_cylinder_of_the_zenit2_is_its_stage_body():
    """The 8 m main cylinder of the URDF (radius 1.95 m), along the body's y axis."""
    from tethered_net_sim.capture_plots import main_cylinder
    from tethered_net_sim.scenario import TargetParams
    from tethered_net_sim.target_model import load_target_geometry

    geometry = load_target_geometry(TargetParams(urdf="zenit2").urdf_path())
    axis, radius, half = main_cylinder(geometry)
    assert radius == pytest.approx(1.95) and half == pytest.approx(4.0)
    np.testing.assert_allclose(np.abs(axis), [0.0, 1.0, 0.0], atol=1e-12)


def test_the_closure_panel_draws_what_the_verdicts_read():
    """Panel (e) of capture.png: the lowest perimeter height on the net's nodes and on the
    tether's segments, against the zero line the closure criterion uses, and the enclosed
    fraction at the samples that have one (once a second) with its 0.9 line; a series from
    an older recording, without the tether column, gets the net's line alone."""
    import matplotlib.pyplot as plt

    from tethered_net_sim.capture_criteria import ENCLOSED_FRACTION
    from tethered_net_sim.capture_plots import _plot_closure

    n = 41
    s = capture_series(n)
    s["perimeter_far_side_min_m"] = np.linspace(3.0, -6.0, n)
    s["tether_perimeter_far_side_min_m"] = np.linspace(2.5, -5.0, n)
    cover = np.full(n, np.nan)
    cover[::10] = [0.95, 0.93, 0.9, 0.88, 0.86]
    s["enclosure_fraction"] = cover
    fig, ax = plt.subplots()
    _plot_closure(ax, s)
    drawn = {line.get_label(): line for line in ax.get_lines()}
    np.testing.assert_array_equal(drawn["lowest of the net perimeter nodes"].get_ydata(),
                                  s["perimeter_far_side_min_m"])
    np.testing.assert_array_equal(drawn["lowest of the tether perimeter segments"].get_ydata(),
                                  s["tether_perimeter_far_side_min_m"])
    assert any(list(line.get_ydata()) == [0.0, 0.0] for line in ax.get_lines())
    twin = [other for other in fig.axes if other is not ax][0]
    cover_line, threshold = twin.get_lines()
    np.testing.assert_array_equal(cover_line.get_ydata(), cover[::10])
    np.testing.assert_array_equal(cover_line.get_xdata(), s["time_s"][::10])
    assert list(threshold.get_ydata()) == [ENCLOSED_FRACTION] * 2
    plt.close(fig)
    old = dict(s)
    del old["tether_perimeter_far_side_min_m"]
    fig, ax = plt.subplots()
    _plot_closure(ax, old)
    assert [line.get_label() for line in ax.get_lines() if not line.get_label().startswith(
        "_")] == ["lowest of the net perimeter nodes"]
    plt.close(fig)
