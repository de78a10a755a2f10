"""The single input adapter: Datasets, arrays, CSV files; trimming and errors."""

import numpy as np
import pytest
import xarray as xr

from chaosfil.transport import as_tracks, msd, read_tracks_csv, step_lengths


def _write(path, text):
    path.write_text(text)
    return path


def test_csv_with_ids_of_unequal_length(tmp_path):
    # track a: t = 0..4, track b: t = 1..3; rows shuffled; extra column ignored
    rows = ["time,x,y,id,extra"]
    for t in range(5):
        rows.append(f"{t},{t * 1.0},{0.0},a,9")
    for t in (3, 1, 2):
        rows.append(f"{t},{0.0},{2.0 * t},b,9")
    p = _write(tmp_path / "tracks.csv", "\n".join(rows) + "\n")
    ds = read_tracks_csv(p)
    assert ds["x"].dims == ("member", "time"), "dims (member, time)"
    assert ds["member"].values.tolist() == ["a", "b"], "string ids, sorted"
    assert ds["time"].values.tolist() == [0, 1, 2, 3, 4], "union time grid"
    assert np.isnan(ds["y"].values[1, 0]) and np.isnan(ds["y"].values[1, 4]), "NaN padding"
    tr = as_tracks(ds)
    assert tr.lengths.tolist() == [5, 3], "padding trimmed per member"
    m = msd(p, lags=[1.0, 2.0])  # a CSV path works directly
    np.testing.assert_allclose(
        m["msd"].values,
        [[1.0, 4.0], [4.0, 16.0]],
        rtol=1e-12,
        err_msg="MSD of the two ballistic CSV tracks",
    )


def test_csv_without_id_is_one_track(tmp_path):
    p = _write(tmp_path / "one.csv", "time,x,y\n0,0,0\n1,1,0\n2,0,0\n3,1,0\n")
    ds = read_tracks_csv(p)
    assert ds.sizes["member"] == 1, "one member without an id column"
    np.testing.assert_allclose(
        step_lengths(p, l_min=0.5), [1.0, 1.0, 1.0], rtol=1e-12, err_msg="zig-zag from CSV"
    )


@pytest.mark.parametrize(
    "text, match",
    [
        ("time,x\n0,1\n", r"lacks column\(s\) \['y'\]"),
        ("time,x,y\n", r"no data rows"),
        ("time,x,y\n0,a,1\n", r"non-numeric"),
        ("time,x,y,id\n0,1,1,1\n0,2,2,1\n", r"repeats an \(id, time\) pair"),
    ],
)
def test_csv_errors(tmp_path, text, match):
    with pytest.raises(ValueError, match=match):
        read_tracks_csv(_write(tmp_path / "bad.csv", text))


def test_array_forms_agree():
    x = np.arange(10.0)
    y = np.zeros(10)
    one = as_tracks((x, y), dt=0.5)
    two = as_tracks((np.stack([x, x]), np.stack([y, y])), t=0.5 * np.arange(10))
    assert len(one) == 1 and len(two) == 2, "(T,) is one track, (N, T) is N tracks"
    np.testing.assert_array_equal(one.t[0], two.t[1], err_msg="dt and t agree")
    assert as_tracks(x, y, need_time=False).t[0][-1] == 9.0, "sample index as time"


def test_dataset_with_time_only_dims():
    ds = xr.Dataset(
        {"x": ("time", np.arange(5.0)), "y": ("time", np.zeros(5))}, coords={"time": np.arange(5.0)}
    )
    assert len(as_tracks(ds)) == 1, "(time,) Dataset is one track"


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (
            {"tracks": (np.r_[0.0, np.nan, 1.0, 2.0], np.zeros(4)), "dt": 1.0},
            r"NaN between finite samples",
        ),
        ({"tracks": (np.r_[0.0, np.inf, 1.0], np.zeros(3)), "dt": 1.0}, r"contains inf"),
        ({"tracks": (np.r_[np.nan, 1.0, np.nan], np.zeros(3)), "dt": 1.0}, r">= 2 finite samples"),
        ({"tracks": (np.zeros(3), np.zeros(4)), "dt": 1.0}, r"same shape"),
        ({"tracks": (np.zeros(3), np.zeros(3)), "dt": 0.0}, r"dt must be > 0"),
        ({"tracks": (np.zeros(3), np.zeros(3)), "dt": 1.0, "t": [0, 1, 2]}, r"either dt or t"),
        ({"tracks": (np.zeros(3), np.zeros(3)), "t": [0, 2, 1]}, r"strictly increasing"),
        ({"tracks": (np.zeros(3), np.zeros(3)), "t": [0, 1]}, r"one entry per sample"),
        ({"tracks": 5}, r"tracks must be an xarray.Dataset"),
        (
            {"tracks": xr.Dataset({"x": ("time", [0.0, 1.0])}, coords={"time": [0, 1]})},
            r"missing 'y'",
        ),
        (
            {"tracks": xr.Dataset({"x": ("time", [0.0, 1.0]), "y": ("time", [0.0, 1.0])})},
            r"coordinate 'time'",
        ),
        (
            {
                "tracks": xr.Dataset(
                    {"x": ("time", [0.0, 1.0]), "y": ("time", [0.0, 1.0])}, coords={"time": [0, 1]}
                ),
                "dt": 1.0,
            },
            r"carries its own time",
        ),
    ],
)
def test_adapter_errors(kwargs, match):
    with pytest.raises(ValueError, match=match):
        as_tracks(**kwargs)


def _tracks_in_L(rng):
    """Two random-walk tracks in units of L (time in L/U0), of different lengths."""
    out = []
    for T, t0 in ((400, 0.0), (250, 3.0)):
        t = t0 + 0.5 * np.arange(T)
        xy = np.cumsum(rng.normal(0.0, 0.6, (2, T)), axis=1)
        out.append((t, xy[0], xy[1]))
    return out


@pytest.mark.parametrize("L_mm, T_s", [(24.0, 0.8), (16.0, None), (28.5, 2.5)])
def test_csv_in_mm_read_with_scales_equals_the_L_unit_tracks(tmp_path, L_mm, T_s):
    from chaosfil.transport import fit_step_lengths

    tracks = _tracks_in_L(np.random.default_rng(4))
    rows = ["track,t_s,x_mm,y_mm"]
    for k, (t, x, y) in enumerate(tracks):
        for ti, xi, yi in zip(t, x, y, strict=True):
            rows.append(
                f"{k},{float(ti * (T_s or 1.0))!r},{float(xi * L_mm)!r},{float(yi * L_mm)!r}"
            )
    p = _write(tmp_path / "mm.csv", "\n".join(rows) + "\n")
    kw = {"time": "t_s", "x": "x_mm", "y": "y_mm", "id": "track"}
    ds = read_tracks_csv(p, length_scale=L_mm, time_scale=T_s, **kw)
    assert ds["x"].attrs["units"] == "L" and ds.attrs["length_scale"] == L_mm
    assert ds["time"].attrs["units"] == ("L/U0" if T_s else "as in file")
    tr = as_tracks(ds)
    for k, (t, x, y) in enumerate(tracks):
        np.testing.assert_allclose(tr.t[k], t, rtol=1e-14, atol=1e-13, err_msg="time in L/U0")
        np.testing.assert_allclose(tr.x[k], x, rtol=1e-14, atol=1e-13, err_msg="x in L")
        np.testing.assert_allclose(tr.y[k], y, rtol=1e-14, atol=1e-13, err_msg="y in L")
    # the same analysis path: steps and fits equal those of the L-unit tracks
    gamma = L_mm / 19.0  # the experiment's W = 19 mm
    ref = np.concatenate([step_lengths((x, y), l_min=1.5 / gamma) for _, x, y in tracks])
    got = step_lengths(ds, gamma=gamma)
    np.testing.assert_allclose(np.sort(got), np.sort(ref), rtol=1e-12, err_msg="step lengths")
    raw = read_tracks_csv(p, **kw)  # unscaled: the file's millimetres
    np.testing.assert_allclose(
        np.sort(step_lengths(raw, l_min=1.5 * 19.0)), np.sort(ref) * L_mm, rtol=1e-12
    )
    f1 = fit_step_lengths(got, 1.5 / gamma, models=("tpl", "te"))
    f2 = fit_step_lengths(ref, 1.5 / gamma, models=("tpl", "te"))
    assert f1.weights == pytest.approx(f2.weights, abs=1e-9), "same fits"
    if T_s:
        m1 = msd(ds, lags=[0.5, 5.0])["msd_mean"].values
        m2 = msd(tracks_to_ds(tracks), lags=[0.5, 5.0])["msd_mean"].values
        np.testing.assert_allclose(m1, m2, rtol=1e-10, err_msg="MSD in L^2 at lags in L/U0")


def tracks_to_ds(tracks):
    times = np.unique(np.concatenate([t for t, _, _ in tracks]))
    X = np.full((len(tracks), times.size), np.nan)
    Y = X.copy()
    for k, (t, x, y) in enumerate(tracks):
        i = np.searchsorted(times, t)
        X[k, i], Y[k, i] = x, y
    return xr.Dataset(
        {"x": (("member", "time"), X), "y": (("member", "time"), Y)},
        coords={"time": times, "member": np.arange(len(tracks))},
    )


@pytest.mark.parametrize(
    "text, match",
    [
        ("time,x,y\n0,1,1\n1,2,zz\n", r"line 3: column 'y' must be a finite number, got 'zz'"),
        ("time,x,y\n0,1,1\n1,nan,2\n", r"line 3: column 'x' must be a finite number, got 'nan'"),
        ("time,x,y\n0,1,1\ninf,1,2\n", r"line 3: column 'time' must be a finite number"),
        ("time,x,y\n0,1,1\n1,2\n", r"line 3: column 'y' is missing"),
        ("time,x,y\n0,1,1\n1,,2\n", r"line 3: column 'x' must be a finite number, got ''"),
    ],
)
def test_csv_value_errors_name_column_line_and_value(tmp_path, text, match):
    with pytest.raises(ValueError, match=match):
        read_tracks_csv(_write(tmp_path / "bad.csv", text))


@pytest.mark.parametrize("kw", ["length_scale", "time_scale"])
@pytest.mark.parametrize("bad", [0.0, -24.0, np.inf, "24", True])
def test_csv_scales_are_validated(tmp_path, kw, bad):
    p = _write(tmp_path / "ok.csv", "time,x,y\n0,0,0\n1,1,0\n")
    with pytest.raises(ValueError, match=rf"{kw} must be a real number in \(0, inf\), got"):
        read_tracks_csv(p, **{kw: bad})
