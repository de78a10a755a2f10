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
