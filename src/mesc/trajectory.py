"""Trajectories as self-describing xarray datasets, saved as CF-conformant NetCDF.

Why NetCDF through xarray: a trajectory is labelled N-D data (time x robot, time x
obstacle) with units and metadata; NetCDF keeps dimensions, coordinates, units and the
scenario itself in one file that xarray, netCDF tools, MATLAB, Julia or R open directly.
It is written as NetCDF-4 (HDF5, through ``h5netcdf``) with zlib compression, and follows
the CF-1.10 conventions; the attributes record which mesc, Python, numpy and numba wrote
it, on which platform, when and with which command.

The file (``mesc run``'s ``trajectory.nc``), as CF wants it:

* ``time(time)``: seconds since the start of the game, ``standard_name = "time"``,
  ``axis = "T"``, units ``"seconds since 1970-01-01 00:00:00"`` (CF asks a time coordinate
  for a reference date; a game has none, so the date is a fixed convention: 0 s is the
  start of the game), no missing values;
* ``robot(robot)``: the robot's index 0, 1, ... (a CF coordinate variable is numeric and
  monotonic); the names (``"pursuer 0"``, ..., ``"evader 0"``) are the auxiliary
  coordinate ``robot_name(robot)`` (``standard_name = "platform_name"``) and the roles the
  auxiliary coordinate ``role(robot)``;
* ``x`` and ``y`` (time, robot): auxiliary coordinates of every robot variable, with
  ``axis = "X"`` / ``"Y"`` (allowed on auxiliary coordinates since CF-1.6): the position
  each sample of a robot is at;
* ``obstacle(obstacle)``: the obstacle's index;
* every variable has a ``long_name``, and ``units`` where it has a unit (``"1"`` for the
  indices).

``xr.open_dataset`` gives that layout (with the times decoded as dates from 1970-01-01:
``ds.time - ds.time[0]`` is the elapsed time; ``decode_times=False`` keeps seconds), and
``cf_xarray`` finds its axes (``ds.cf["T"]``, ``ds.cf.axes``: T, X, Y) and standard names
(``ds.cf.standard_names``: ``time``, ``platform_name``).  :func:`load_trajectory` and
:func:`to_dataset` give the same variables in xarray's way: time in seconds, and the robot
names as the ``robot`` coordinate (``ds.sel(robot="evader 0")``).  :func:`load_trajectory`
also reads the files of earlier versions (names in the ``robot`` coordinate, time in
``"s"``).

The CF checker ``cfchecks`` (cfchecker 4.1) finds no error in the file but one: it knows
the conventions up to CF-1.8, so it reports that ``Conventions = "CF-1.10"`` "does not
appear to contain CF Convention data"; checked against CF-1.8 the file has no error
(``tests/test_conformance.py``).

    >>> import xarray as xr                                      # doctest: +SKIP
    >>> ds = xr.open_dataset("out/trajectory.nc")                # doctest: +SKIP
    >>> df = ds[["x", "y", "vx", "vy"]].to_dataframe()          # doctest: +SKIP
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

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

#: Units of the time coordinate: CF asks a reference date of a time coordinate; 0 s is the
#: start of the game (a game has no calendar date: the date is a fixed convention).
TIME_UNITS = "seconds since 1970-01-01 00:00:00"

_TIME_ATTRS = {
    "standard_name": "time",
    "axis": "T",
    "long_name": "time since the start of the game",
    "units": TIME_UNITS,
    "calendar": "standard",
    "comment": "0 s is the start of the game; the reference date is a convention, not a date",
}
#: the positions are the auxiliary coordinates X and Y of every robot variable
_AXES = {"x": "X", "y": "Y"}
_NAME_ATTRS = {"standard_name": "platform_name", "long_name": "robot name"}
_ROLE_ATTRS = {"long_name": "role of the robot: pursuer, evader, or robot (an autopilot test)"}
_INDEX_ATTRS = {
    "robot": {"long_name": "robot index (engine order: pursuers, then evaders)", "units": "1"},
    "obstacle": {"long_name": "obstacle index", "units": "1"},
}


def to_dataset(result, b: int = 0, scenario=None, metrics: dict | None = None):
    """Game ``b`` of a :class:`~mesc.engine.Result` as an :class:`xarray.Dataset`.

    Parameters
    ----------
    result : Result
        A run with a recorded trajectory.
    b : int
        The game.
    scenario : Scenario, optional
        Stored as TOML text in the attributes (``scenario_toml``).
    metrics : dict, optional
        Stored as JSON in the attributes (``metrics_json``).

    Returns
    -------
    xarray.Dataset
        Dimensions ``time`` (s since the start of the game), ``robot`` and ``obstacle``.
        The coordinate ``robot`` holds the names (``"pursuer 0"``, ..., ``"evader 0"``; in
        an autopilot test without pursuers, experiment A, ``"robot"`` or ``"robot 0"``,
        ...), ``role`` says ``"pursuer"``, ``"evader"`` or ``"robot"``, and the positions
        ``x``, ``y`` are coordinates (CF axes X and Y).  Every variable carries
        ``long_name`` and, where it has a unit, ``units``; ``target`` (the evader each
        pursuer chases) is only written where there are pursuers.  The scenario's ``kind``
        is an attribute.  :func:`save_dataset` writes it in CF's layout (see the module
        docstring).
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
    variables = {
        k: (
            ("time", "robot"),
            np.asarray(v),
            {"units": _ROBOT_VARS[k][0], "long_name": _ROBOT_VARS[k][1]},
        )
        for k, v in data.items()
    }
    for k, axis in _AXES.items():
        variables[k][2]["axis"] = axis
    ds = xr.Dataset(
        {k: v for k, v in variables.items() if k not in _AXES},
        coords={
            "time": ("time", np.asarray(result.t, dtype=np.float64), dict(_TIME_ATTRS)),
            "robot": ("robot", np.array(batch.names), dict(_NAME_ATTRS)),
            "role": ("robot", np.array(roles), dict(_ROLE_ATTRS)),
            **{k: variables[k] for k in _AXES},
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
        ds = ds.assign_coords(
            obstacle=("obstacle", np.arange(k, dtype=np.int64), dict(_INDEX_ATTRS["obstacle"]))
        )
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
    """Game ``b``'s robot trajectories as a long :class:`pandas.DataFrame`.

    Parameters
    ----------
    result : Result
        A run with a recorded trajectory.
    b : int
        The game.

    Returns
    -------
    pandas.DataFrame
        Indexed by (time, robot name); a column per robot variable (``x``, ``y``, ``theta``,
        ..., ``role``).
    """
    ds = to_dataset(result, b, result.scenario(b))
    names = [k for k, v in ds.data_vars.items() if v.dims == ("time", "robot")]
    df = ds[names].to_dataframe()  # with the coordinates x, y and role
    return df[[*_AXES, *names, "role"]]


def _to_cf(ds):
    """The file's layout of a :func:`to_dataset` dataset: the names as the auxiliary
    coordinate ``robot_name``, the ``robot`` coordinate the index (see the module docstring)."""
    if "robot_name" in ds.variables or ds["robot"].dtype.kind not in "OUS":
        return ds
    names = ds["robot"]
    out = ds.drop_vars("robot")
    return out.assign_coords(
        robot=("robot", np.arange(names.size, dtype=np.int64), dict(_INDEX_ATTRS["robot"])),
        robot_name=("robot", names.values.astype(str), dict(names.attrs)),
    )


def _from_cf(ds):
    """The layout of :func:`to_dataset` from a file's: the names back in the ``robot``
    coordinate, ``x`` and ``y`` coordinates (files of earlier versions: as they are, but
    for that)."""
    if "robot_name" in ds.variables:
        names = ds["robot_name"]
        ds = ds.drop_vars(["robot", "robot_name"]).assign_coords(
            robot=("robot", names.values.astype(str), dict(names.attrs))
        )
    coords = [k for k in _AXES if k in ds.data_vars]
    return ds.set_coords(coords) if coords else ds


def save_dataset(
    ds,
    path: str | Path,
    provenance: dict[str, str] | None = None,
    *,
    shown: str | Path | None = None,
) -> None:
    """Write a trajectory dataset as compressed NetCDF-4 in CF-1.10's layout.

    The file is made in memory and then written: HDF5 writing to a full disk itself ends
    in a crash of the process (a segmentation fault after its traceback); this way a full
    disk is one line naming the file and its size (:func:`mesc._output.write_bytes`).

    Parameters
    ----------
    ds : xarray.Dataset
        From :func:`to_dataset` (or :func:`load_trajectory`).
    path : str or Path
        The file.
    provenance : dict, optional
        See :func:`mesc._output.provenance` (default: this process's); added to the global
        attributes, with a CF ``history`` line ``"DATE: COMMAND (mesc VERSION)"``.
    shown : str or Path, optional
        The file's name in an error message (default ``path``; a run gives its final name,
        not the temporary folder's).
    """
    import io

    from ._output import provenance as current
    from ._output import write_bytes

    prov = current() if provenance is None else provenance
    ds = _to_cf(ds.copy())
    ds.attrs.update(
        {
            "Conventions": "CF-1.10",
            "source": f"mesc {prov['mesc_version']}",
            "history": f"{prov['date']}: {prov['command']} (mesc {prov['mesc_version']})",
            **{f"mesc_{k}" if not k.startswith("mesc_") else k: v for k, v in prov.items()},
        }
    )
    encoding: dict[str, dict] = {}
    for name, var in ds.variables.items():
        enc: dict = {}
        if var.dtype.kind in "fiu" and var.ndim > 0:
            enc.update(zlib=True, complevel=4, shuffle=True)
        if name in ds.dims:  # a CF coordinate variable has no missing values
            enc["_FillValue"] = None
        if var.dtype.kind in "OUS":  # text as CF's char arrays (string length last)
            enc.update(dtype="S1", char_dim_name=f"{name}_strlen")
        if enc:
            encoding[str(name)] = enc
    buf = io.BytesIO()
    ds.to_netcdf(buf, engine="h5netcdf", format="NETCDF4", encoding=encoding)
    write_bytes(Path(path), buf.getvalue(), shown)


def load_trajectory(path: str | Path):
    """Open a trajectory file written by ``mesc run`` as an :class:`xarray.Dataset`.

    Parameters
    ----------
    path : str or Path
        A ``trajectory.nc`` of this or an earlier version of mesc.

    Returns
    -------
    xarray.Dataset
        The layout of :func:`to_dataset`: time in seconds since the start of the game, the
        robot names in the ``robot`` coordinate.

    Raises
    ------
    MescError
        The file cannot be read.
    """
    import xarray as xr

    from .errors import MescError

    try:
        ds = xr.load_dataset(path, decode_times=False)
    except (OSError, ValueError, TypeError) as exc:
        raise MescError(f"{path}: cannot read the trajectory file ({exc})") from None
    return _from_cf(ds)


def trajectory_source(source, name: str, path: str | Path | None) -> tuple[Any, Path, Path | None]:
    """What a writer of a recorded game reads and where it writes (``mesc replay``,
    ``mesc export``).

    Parameters
    ----------
    source : str, Path or xarray.Dataset
        A ``trajectory.nc``, a ``mesc run`` folder holding one, or the dataset itself.
    name : str
        The file written by default, beside the trajectory file.
    path : str, Path or None
        The file asked for (None: the default; needed when ``source`` is a dataset).

    Returns
    -------
    (xarray.Dataset, pathlib.Path, pathlib.Path or None)
        The dataset (:func:`load_trajectory`), the file to write, the file read.
    """
    from .errors import ParameterError

    if isinstance(source, (str, Path)):
        src = Path(source)
        if src.is_dir():
            src = src / "trajectory.nc"
        if not src.exists():
            raise ParameterError(f"{src}: no trajectory file (write one with `mesc run`)")
        ds, default, read = load_trajectory(src), src.parent / name, src
    else:
        ds, default, read = source, None, None
    if path is None:
        if default is None:
            raise ParameterError("`path` is needed when the source is a dataset")
        path = default
    return ds, Path(path), read
