"""Trajectories as self-describing xarray datasets, saved as NetCDF.

Why NetCDF through xarray: a trajectory is labelled N-D data (time x robot, time x
obstacle) with units and metadata; NetCDF keeps dimensions, coordinates, units and the
scenario itself in one file that xarray, netCDF tools, MATLAB, Julia or R open directly.
It is written as NetCDF-4 (HDF5, through ``h5netcdf``) with zlib compression, and follows
the CF-1.10 conventions (``Conventions``, ``history``, ``units``, ``long_name``); the
attributes record which mesc, Python, numpy and numba wrote it, on which platform, when
and with which command.

    >>> import xarray as xr                                      # doctest: +SKIP
    >>> ds = xr.open_dataset("out/trajectory.nc")                # doctest: +SKIP
    >>> df = ds[["x", "y", "vx", "vy"]].to_dataframe()          # doctest: +SKIP
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from .params import ROW

_ROBOT_VARS = {
    "x": ("m", "x position of the centre C (earth frame)"),
    "y": ("m", "y position of the centre C (earth frame)"),
    "theta": ("rad", "heading"),
    "v": ("m/s", "body-frame linear velocity, eq. (8)"),
    "omega": ("rad/s", "angular velocity, eq. (8)"),
    "vx": ("m/s", "earth-frame velocity, x"),
    "vy": ("m/s", "earth-frame velocity, y"),
    "command_vx": ("m/s", "desired earth-frame velocity given to the autopilot, x"),
    "command_vy": ("m/s", "desired earth-frame velocity given to the autopilot, y"),
    "tau_r": ("N m", "right wheel torque, eq. (9)"),
    "tau_l": ("N m", "left wheel torque, eq. (9)"),
    "waypoint_x": ("m", "moving waypoint x_r, eq. (19)"),
    "waypoint_y": ("m", "moving waypoint y_r, eq. (20)"),
}


def to_dataset(result, b: int = 0, scenario=None, metrics: dict | None = None):
    """Game ``b`` of a :class:`~mesc.engine.Result` as an :class:`xarray.Dataset`.

    Dimensions ``time`` (s), ``robot`` (names ``"pursuer 0"``, ..., ``"evader 0"``; in an
    autopilot test without pursuers, experiment A, ``"robot"`` or ``"robot 0"``, ...) and
    ``obstacle``; the coordinate ``role`` says ``"pursuer"``, ``"evader"`` or ``"robot"``.
    Every variable carries ``units`` and ``long_name``; ``target`` (the evader each
    pursuer chases) is only written where there are pursuers.  The scenario (as TOML
    text), its ``kind`` and the metrics (as JSON) are stored in the attributes.
    """
    import xarray as xr

    from . import __version__
    from .errors import ParameterError

    if result.t.size == 0:
        raise ParameterError("the result has no recorded trajectory (record_every = 0)")
    batch = result.batch
    sc = scenario if scenario is not None else result.scenario(b)
    kind = None if sc is None else sc.kind
    n_p, n_r = batch.n_pursuers, batch.n_robots
    # an autopilot test has no game: its robots follow schedules and nobody chases them
    roles = ["pursuer"] * n_p + ["robot" if kind == "autopilot" and not n_p else "evader"] * (
        n_r - n_p
    )
    st = result.states()
    wp = result.waypoints()
    data = {
        "x": st["x"][b], "y": st["y"][b], "theta": st["theta"][b], "v": st["v"][b],
        "omega": st["omega"][b], "vx": st["vx"][b], "vy": st["vy"][b],
        "command_vx": result.command[b, :, :, 0], "command_vy": result.command[b, :, :, 1],
        "tau_r": result.torque[b, :, :, 0], "tau_l": result.torque[b, :, :, 1],
        "waypoint_x": wp[b, :, :, 0], "waypoint_y": wp[b, :, :, 1],
    }  # fmt: skip
    ds = xr.Dataset(
        {
            k: (
                ("time", "robot"),
                np.asarray(v),
                {"units": _ROBOT_VARS[k][0], "long_name": _ROBOT_VARS[k][1]},
            )
            for k, v in data.items()
        },
        coords={
            "time": ("time", result.t, {"units": "s", "long_name": "simulation time"}),
            "robot": ("robot", np.array(batch.names)),
            "role": ("robot", np.array(roles)),
        },
    )
    if n_p and result.group is not None and result.group.shape[1] == result.t.size:
        # evader chased (index), per robot; -1 for the evaders themselves
        grp = np.full((result.t.size, n_r), -1, dtype=np.int64)
        grp[:, :n_p] = result.group[b]
        ds["target"] = (
            ("time", "robot"),
            grp,
            {"units": "1", "long_name": "evader index chased (mesc.allocation); -1: evader"},
        )
    k = batch.obs_pos.shape[1]
    if k:
        obs = result.obstacles[b]
        ds["obstacle_x"] = (
            ("time", "obstacle"),
            obs[..., 0],
            {"units": "m", "long_name": "obstacle centre x"},
        )
        ds["obstacle_y"] = (
            ("time", "obstacle"),
            obs[..., 1],
            {"units": "m", "long_name": "obstacle centre y"},
        )
        ds["obstacle_radius"] = (
            ("obstacle",),
            batch.obs_radius[b],
            {"units": "m", "long_name": "obstacle radius"},
        )
        ds = ds.assign_coords(obstacle=np.arange(k))
    ds.attrs.update(
        {
            "title": "mesc trajectory",
            "mesc_version": __version__,
            "model": batch.simulation.model,
            "dt_s": batch.simulation.dt,
            "k_way": float(batch.params[b, ROW.k_way]),
            "status": int(result.status[b]),
        }
    )
    if kind is not None:
        ds.attrs["kind"] = kind
    if scenario is not None:
        from .scenario_file import dumps

        ds.attrs["scenario_toml"] = dumps(scenario)
    if metrics is not None:
        ds.attrs["metrics_json"] = json.dumps(metrics)
    return ds


def to_pandas(result, b: int = 0):
    """Game ``b``'s robot trajectories as a long :class:`pandas.DataFrame` (time, robot)."""
    ds = to_dataset(result, b, result.scenario(b))
    names = [k for k, v in ds.data_vars.items() if v.dims == ("time", "robot")]
    return ds[names].to_dataframe()


def save_dataset(ds, path: str | Path, provenance: dict[str, str] | None = None) -> None:
    """Write a trajectory dataset as compressed NetCDF-4 (CF-1.10 attributes).

    ``provenance`` (see :func:`mesc._output.provenance`; default: this process's) is added
    to the global attributes, with a CF ``history`` line ``"DATE: COMMAND (mesc VERSION)"``.
    """
    from ._output import provenance as current

    prov = current() if provenance is None else provenance
    ds = ds.copy()
    ds.attrs.update(
        {
            "Conventions": "CF-1.10",
            "source": f"mesc {prov['mesc_version']}",
            "history": f"{prov['date']}: {prov['command']} (mesc {prov['mesc_version']})",
            **{f"mesc_{k}" if not k.startswith("mesc_") else k: v for k, v in prov.items()},
        }
    )
    encoding = {
        name: {"zlib": True, "complevel": 4, "shuffle": True}
        for name, var in ds.variables.items()
        if var.dtype.kind in "fiu" and var.ndim > 0
    }
    ds.to_netcdf(path, engine="h5netcdf", format="NETCDF4", encoding=encoding)


def load_trajectory(path: str | Path):
    """Open a trajectory file written by ``mesc run`` as an :class:`xarray.Dataset`."""
    import xarray as xr

    from .errors import MescError

    try:
        return xr.load_dataset(path)
    except (OSError, ValueError, TypeError) as exc:
        raise MescError(f"{path}: cannot read the trajectory file ({exc})") from None
