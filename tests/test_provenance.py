"""Provenance in sweep.json, the Parquet chunks and trajectory.nc; SQL-friendly columns."""

from __future__ import annotations

import json
import platform

import numpy as np
import pyarrow.parquet as pq
import pytest

import mesc
from mesc import cli
from mesc._output import provenance

KEYS = {
    "mesc_version",
    "command",
    "date",
    "python_version",
    "numpy_version",
    "numba_version",
    "platform",
}


def test_provenance_names_versions_command_date_platform():
    import numba

    p = provenance(["mesc", "run", "C1", "--out", "a b"])
    assert set(p) == KEYS
    assert p["mesc_version"] == mesc.__version__
    assert p["command"] == "mesc run C1 --out 'a b'"
    assert p["numba_version"] == numba.__version__ and p["numpy_version"] == np.__version__
    assert p["python_version"] == platform.python_version()
    assert p["date"].endswith("+00:00") and p["date"][:2] == "20"


@pytest.fixture(scope="module")
def sweep_dir(tmp_path_factory):
    out = tmp_path_factory.mktemp("prov") / "s"
    path = out.parent / "grid.toml"
    text = mesc.dumps(mesc.shipped("PEG_random")) + (
        '\n[sweep]\ngrid = { "controller.k_at" = [0.0005, 0.0009] }\n'
    )
    path.write_text(text)
    argv = ["sweep", str(path), "--count", "2", "--out", str(out), "--quiet"]
    argv += ["--set", "simulation.duration=2"]
    assert cli.main(argv) == 0
    return out


def test_sweep_json_records_provenance(sweep_dir):
    man = json.loads((sweep_dir / "sweep.json").read_text())
    assert set(man["provenance"]) == KEYS
    assert "sweep" in man["provenance"]["command"]
    assert (sweep_dir / ".mesc-output").exists()


def test_parquet_key_value_metadata_and_sql_column_names(sweep_dir):
    (chunk,) = sorted((sweep_dir / "chunks").glob("chunk-*.parquet"))
    meta = pq.read_schema(chunk).metadata
    prov = json.loads(meta[b"mesc_provenance"])
    assert set(prov) == KEYS and prov["mesc_version"] == mesc.__version__
    names = pq.read_schema(chunk).names
    assert "controller_k_at" in names
    assert all(n.replace("_", "a").isalnum() and not n[0].isdigit() for n in names)


def test_summarize_groups_by_the_sql_column(sweep_dir, capsys):
    assert cli.main(["summarize", str(sweep_dir)]) == 0
    text = capsys.readouterr().out
    assert "controller_k_at = 0.0005" in text and "incomplete" not in text


def test_trajectory_is_compressed_netcdf4_with_cf_attributes(tmp_path):
    import h5py
    import xarray as xr

    out = tmp_path / "r"
    argv = ["run", "C1", "--set", "simulation.duration=5", "--out", str(out), "--quiet"]
    assert cli.main(argv) == 0
    path = out / "trajectory.nc"
    with h5py.File(path, "r") as f:  # NetCDF-4 is HDF5
        assert f["x"].compression == "gzip"
    ds = xr.open_dataset(path)
    assert ds.attrs["Conventions"] == "CF-1.10"
    assert "mesc" in ds.attrs["history"] and "run C1" in ds.attrs["history"]
    for key in KEYS - {"mesc_version"}:
        assert ds.attrs[f"mesc_{key}"]
    assert ds.attrs["mesc_version"] == mesc.__version__
    assert ds["x"].attrs["units"] == "m"
    ds.close()
    # same numbers as NetCDF-3, in a smaller file
    plain = tmp_path / "plain.nc"
    mesc.load_trajectory(path).to_netcdf(plain, engine="scipy", format="NETCDF3_64BIT")
    assert path.stat().st_size < plain.stat().st_size
    np.testing.assert_array_equal(mesc.load_trajectory(plain)["x"], mesc.load_trajectory(path)["x"])
