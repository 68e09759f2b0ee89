"""TOML scenario files: load (validated), dump, and the paper's shipped scenarios.

The format is documented in ``docs/scenarios.md``.  Every error names the file, the field
with its path (``pursuers[2].position``), the value and what was expected; unknown keys are
rejected, with a suggestion when one is close to a known key.
"""

from __future__ import annotations

import difflib
import json
import math
import tomllib
from collections.abc import Set as AbstractSet
from dataclasses import fields
from importlib import resources
from pathlib import Path
from typing import Any

from .allocation import Allocation
from .errors import MescError, ScenarioError
from .params import (
    ActuationParams,
    AutopilotParams,
    DisturbanceParams,
    EscParams,
    RobotParams,
    SensingParams,
    SimulationParams,
)
from .world import Evader, Obstacle, Pursuer, RandomSpec, Scenario, Schedule

_TOP = {
    "name",
    "kind",
    "description",
    "simulation",
    "robot",
    "controller",
    "pursuers",
    "evaders",
    "obstacles",
    "random",
    "sweep",
    "tune",
    "allocation",
    "sensing",
    "actuation",
    "disturbance",
}
_SIM = {f.name for f in fields(SimulationParams)} | {"seed"}
_ROBOT = {f.name for f in fields(RobotParams)}
_ESC = {f.name for f in fields(EscParams)} - {"options"}
_AP = {f.name for f in fields(AutopilotParams)}
_PURSUER = {"position", "heading", "speed", "target"}
_EVADER = {"position", "heading", "speed", "velocity", "schedule"}  # + the strategies
_OBSTACLE = {"position", "radius", "velocity", "schedule"}
_RANDOM = {f.name for f in fields(RandomSpec)}
_ALLOCATION = {"rule", "period"}
#: The imperfection tables (mesc.imperfections): name -> (dataclass, fields that may be inf).
IMPERFECTIONS: dict[str, tuple[type, frozenset[str]]] = {
    "sensing": (SensingParams, frozenset()),
    "actuation": (ActuationParams, frozenset({"torque_limit", "wheel_speed_limit"})),
    "disturbance": (DisturbanceParams, frozenset()),
}


class _Ctx:
    def __init__(self, source: str) -> None:
        self.source = source

    def fail(self, path: str, message: str) -> ScenarioError:
        return ScenarioError(f"{self.source}: `{path}` {message}")

    def keys(self, table: Any, allowed: set[str], path: str) -> dict:
        if not isinstance(table, dict):
            raise self.fail(path, f"must be a table, got {table!r}")
        for key in table:
            if key not in allowed:
                close = difflib.get_close_matches(key, sorted(allowed), n=1, cutoff=0.6)
                hint = (
                    f"; did you mean `{close[0]}`?"
                    if close
                    else f"; expected one of: {', '.join(sorted(allowed))}"
                )
                full = f"{path}.{key}" if path else key
                raise ScenarioError(f"{self.source}: unknown key `{full}`{hint}")
        return table

    def number(
        self, value: Any, path: str, *, positive: bool = False, allow_inf: bool = False
    ) -> float:
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise self.fail(path, f"must be a number, got {value!r}")
        if math.isnan(value) or (math.isinf(value) and not allow_inf):
            raise self.fail(path, f"must be a finite number, got {value!r}")
        # 1e9 in any unit is physically absurd here, and larger values overflow the step
        if math.isfinite(value) and abs(value) > 1e9:
            raise self.fail(path, f"must be at most 1e9 in magnitude, got {value!r}")
        if positive and value <= 0:
            raise self.fail(path, f"must be positive, got {value!r}")
        return float(value)

    def integer(
        self, value: Any, path: str, *, minimum: int = 0, maximum: int | None = None
    ) -> int:
        if isinstance(value, bool) or not isinstance(value, int) or value < minimum:
            raise self.fail(path, f"must be an integer >= {minimum}, got {value!r}")
        if maximum is not None and value > maximum:
            raise self.fail(path, f"must be an integer <= {maximum}, got {value!r}")
        return value

    def vec2(self, value: Any, path: str) -> tuple[float, float]:
        if not isinstance(value, list) or len(value) != 2:
            raise self.fail(path, f"must be a pair of numbers [x, y], got {value!r}")
        return self.number(value[0], f"{path}[0]"), self.number(value[1], f"{path}[1]")

    def text(self, value: Any, path: str) -> str:
        if not isinstance(value, str):
            raise self.fail(path, f"must be a string, got {value!r}")
        return value


def _params(
    ctx: _Ctx, cls, table: dict, path: str, inf_ok: AbstractSet[str] = frozenset(), **extra: Any
):
    kwargs: dict[str, Any] = dict(extra)
    for f in fields(cls):
        if f.name not in table or f.name in extra:
            continue
        value = table[f.name]
        if f.type in ("float", float):
            kwargs[f.name] = ctx.number(value, f"{path}.{f.name}", allow_inf=f.name in inf_ok)
        elif f.type in ("int", int):
            kwargs[f.name] = ctx.integer(value, f"{path}.{f.name}")
        else:
            kwargs[f.name] = ctx.text(value, f"{path}.{f.name}")
    try:
        return cls(**kwargs)
    except MescError as exc:
        raise ScenarioError(f"{ctx.source}: {exc}") from None


def _schedule(ctx: _Ctx, value: Any, path: str) -> Schedule:
    if not isinstance(value, list) or not value:
        raise ctx.fail(path, f"must be a non-empty list of [t, vx, vy] rows, got {value!r}")
    times, vels = [], []
    for k, row in enumerate(value):
        if not isinstance(row, list) or len(row) != 3:
            raise ctx.fail(f"{path}[{k}]", f"must be [t, vx, vy], got {row!r}")
        t = ctx.number(row[0], f"{path}[{k}][0]")
        times.append(t)
        vels.append((ctx.number(row[1], f"{path}[{k}][1]"), ctx.number(row[2], f"{path}[{k}][2]")))
    if times[0] != 0.0:
        raise ctx.fail(
            f"{path}[0][0]", f"must be 0 (the schedule starts at t = 0), got {times[0]!r}"
        )
    for k in range(1, len(times)):
        if times[k] <= times[k - 1]:
            raise ctx.fail(
                f"{path}[{k}][0]",
                f"must be later than the previous row's {times[k - 1]!r}, got {times[k]!r}",
            )
    return Schedule(tuple(times), tuple(vels))


def _from_table(ctx: _Ctx, cls, table: Any, path: str):
    """A parameter dataclass from a table, each field read by its annotation (float, int,
    bool, str, a list of [x, y]); required fields must be there; the dataclass validates."""
    import dataclasses

    ctx.keys(table, {f.name for f in fields(cls)}, path)
    kw: dict[str, Any] = {}
    for f in fields(cls):
        if f.name not in table:
            if f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING:
                raise ctx.fail(f"{path}.{f.name}", "is missing")
            continue
        value, where = table[f.name], f"{path}.{f.name}"
        kind = f.type if isinstance(f.type, str) else getattr(f.type, "__name__", str(f.type))
        if kind == "float":
            kw[f.name] = ctx.number(value, where, allow_inf=True)
        elif kind == "int":
            kw[f.name] = ctx.integer(value, where)
        elif kind == "bool":
            if not isinstance(value, bool):
                raise ctx.fail(where, f"must be true or false, got {value!r}")
            kw[f.name] = value
        elif kind == "str":
            kw[f.name] = ctx.text(value, where)
        elif kind.startswith("tuple[tuple[float, float]"):
            if not isinstance(value, list) or not value:
                raise ctx.fail(where, f"must be a non-empty list of [x, y], got {value!r}")
            kw[f.name] = tuple(ctx.vec2(v, f"{where}[{k}]") for k, v in enumerate(value))
        else:
            kw[f.name] = value
    try:
        return cls(**kw)
    except (MescError, ValueError, TypeError) as exc:  # a plug-in's dataclass may raise these
        import re

        # the dataclass names its field (`flee.speed`): name it by its place in the file
        names = {f.name for f in fields(cls)}
        msg = re.sub(
            r"`[\w.\[\]]*?\.?(\w+)`",
            lambda m: f"`{path}.{m.group(1)}`" if m.group(1) in names else m.group(0),
            str(exc),
            count=1,
        )
        raise ScenarioError(f"{ctx.source}: {msg}") from None


def _strategy(ctx: _Ctx, kind: str, table: Any, path: str):
    from .evaders import strategy_named

    return _from_table(ctx, strategy_named(kind).params, table, path)


def _motion(ctx: _Ctx, e: dict, path: str, what: str):
    """A mover's strategy and schedule (evaders and obstacles alike)."""
    from .evaders import strategies, strategy_named

    kinds = [k for k in strategies() if k in e]
    if len(kinds) > 1:
        raise ctx.fail(
            path, f"may have one strategy ({', '.join(strategies())}), got {', '.join(kinds)}"
        )
    strategy = _strategy(ctx, kinds[0], e[kinds[0]], f"{path}.{kinds[0]}") if kinds else None
    needs_motion = not kinds or strategy_named(kinds[0]).uses_motion
    if what == "evader" and needs_motion and ("velocity" in e) == ("schedule" in e):
        raise ctx.fail(
            path,
            "must give exactly one of `velocity = [vx, vy]` or `schedule = [[t, vx, vy], ...]`",
        )
    if what == "obstacle" and "velocity" in e and "schedule" in e:
        raise ctx.fail(
            path, "takes `velocity = [vx, vy]` or `schedule = [[t, vx, vy], ...]`, not both"
        )
    if not needs_motion and ("velocity" in e or "schedule" in e):
        raise ctx.fail(path, f"with `{kinds[0]}` takes no `velocity` or `schedule`")
    if "velocity" in e:
        motion = Schedule.constant(ctx.vec2(e["velocity"], f"{path}.velocity"))
    elif "schedule" in e:
        motion = _schedule(ctx, e["schedule"], f"{path}.schedule")
    else:
        motion = Schedule.constant((0.0, 0.0))
    return strategy, motion


def _controller(ctx: _Ctx, table: Any):
    """The ``[controller]`` table: the kind, the shared potentials, the kind's own fields
    (checked against its registered dataclass) and the autopilot gains."""
    from .controllers import get_controller, kinds, owners_of

    if not isinstance(table, dict):
        raise ctx.fail("controller", f"must be a table, got {table!r}")
    ctl = dict(table)
    kind = "modified"
    if "kind" in ctl:
        k = ctx.text(ctl["kind"], "controller.kind")
        try:
            kind = get_controller(k).name
        except MescError as exc:
            if k in kinds():  # an installed plug-in that failed to load: say why
                raise ScenarioError(f"{ctx.source}: `controller.kind`: {exc}") from None
            raise ctx.fail(
                "controller.kind",
                f"must be a registered controller kind ({', '.join(map(repr, kinds()))}; "
                f"'esc' = standard, 'mesc' = modified), got {k!r}",
            ) from None
        ctl["kind"] = kind
    spec = get_controller(kind)
    own = {f.name for f in fields(spec.params)}
    for key in ctl:
        if key in _ESC or key in _AP or key in own:
            continue
        others = owners_of(key)
        if others:
            raise ScenarioError(
                f"{ctx.source}: `controller.{key}` is a parameter of controller kind "
                f"{', '.join(map(repr, others))}, not of {kind!r}; remove it, or set "
                "`controller.kind` to that kind (a kind's own parameters are accepted with "
                "that kind only)"
            )
    ctx.keys(ctl, _ESC | _AP | own, "controller")
    options = _from_table(
        ctx, spec.params, {k: v for k, v in ctl.items() if k in own}, "controller"
    )
    esc = _params(
        ctx, EscParams, {k: v for k, v in ctl.items() if k in _ESC}, "controller",
        {"d_range", "r_obs"}, options=options,
    )  # fmt: skip
    autopilot = _params(
        ctx, AutopilotParams, {k: v for k, v in ctl.items() if k in _AP}, "controller"
    )
    return esc, autopilot


def _array(ctx: _Ctx, doc: dict, key: str) -> list:
    value = doc.get(key, [])
    if not isinstance(value, list) or any(not isinstance(v, dict) for v in value):
        raise ctx.fail(key, f"must be an array of tables ([[{key}]]), got {value!r}")
    return value


def parse_scenario(doc: dict, source: str = "<scenario>") -> Scenario:
    """Build a validated :class:`Scenario` from a parsed TOML document."""
    ctx = _Ctx(source)
    ctx.keys(doc, _TOP, "")
    if "sweep" in doc:  # read by `mesc sweep`; its structure is checked here
        from .sweep import parse_sweep_table

        parse_sweep_table(doc["sweep"], source)
    if "tune" in doc and not isinstance(doc["tune"], dict):  # read by `mesc tune`
        raise ctx.fail("tune", f"must be a table (docs/tuning.md), got {doc['tune']!r}")
    name = ctx.text(doc.get("name", Path(source).stem), "name")
    kind = ctx.text(doc.get("kind", "game"), "kind")
    description = ctx.text(doc.get("description", ""), "description")
    sim_t = ctx.keys(doc.get("simulation", {}), _SIM, "simulation")
    seed = ctx.integer(sim_t.get("seed", 0), "simulation.seed")
    sim = _params(
        ctx, SimulationParams, {k: v for k, v in sim_t.items() if k != "seed"}, "simulation"
    )
    robot = _params(
        ctx,
        RobotParams,
        ctx.keys(doc.get("robot", {}), _ROBOT, "robot"),
        "robot",
        {"speed_limit", "turn_rate_limit"},
    )
    esc, autopilot = _controller(ctx, doc.get("controller", {}))

    rnd_t = doc.get("random")
    drawn: set[int] = set()
    random = None
    if rnd_t is not None:
        ctx.keys(rnd_t, _RANDOM, "random")
        kw: dict[str, Any] = {}
        if "pursuers" in rnd_t:
            idx = rnd_t["pursuers"]
            if not isinstance(idx, list):
                raise ctx.fail("random.pursuers", f"must be a list of pursuer indices, got {idx!r}")
            kw["pursuers"] = tuple(
                ctx.integer(i, f"random.pursuers[{k}]") for k, i in enumerate(idx)
            )
            drawn = set(kw["pursuers"])
        for key in ("pursuer_box", "obstacle_box"):
            if key in rnd_t:
                box = rnd_t[key]
                if not isinstance(box, list) or len(box) != 2:
                    raise ctx.fail(
                        f"random.{key}", f"must be [[x_min, x_max], [y_min, y_max]], got {box!r}"
                    )
                kw[key] = tuple(ctx.vec2(row, f"random.{key}[{k}]") for k, row in enumerate(box))
        if "obstacles" in rnd_t:
            kw["obstacles"] = ctx.integer(rnd_t["obstacles"], "random.obstacles", maximum=10_000)
        for key in ("obstacle_radius", "min_separation"):
            if key in rnd_t:
                kw[key] = ctx.number(rnd_t[key], f"random.{key}")
        if "max_tries" in rnd_t:
            kw["max_tries"] = ctx.integer(
                rnd_t["max_tries"], "random.max_tries", minimum=1, maximum=10_000_000
            )
        try:
            random = RandomSpec(**kw)
        except MescError as exc:
            raise ScenarioError(f"{source}: {exc}") from None

    pursuers = []
    for i, p in enumerate(_array(ctx, doc, "pursuers")):
        path = f"pursuers[{i}]"
        ctx.keys(p, _PURSUER, path)
        if "position" in p:
            pos = ctx.vec2(p["position"], f"{path}.position")
        elif i in drawn:
            pos = (0.0, 0.0)  # placeholder: drawn by Scenario.realize
        else:
            raise ctx.fail(
                f"{path}.position",
                "is missing (give [x, y], or list the pursuer in random.pursuers)",
            )
        pursuers.append(
            Pursuer(
                pos,
                ctx.number(p.get("heading", 0.0), f"{path}.heading"),
                ctx.number(p.get("speed", 0.0), f"{path}.speed"),
                ctx.integer(p.get("target", 0), f"{path}.target"),
            )
        )
    evaders = []
    for j, e in enumerate(_array(ctx, doc, "evaders")):
        path = f"evaders[{j}]"
        from .evaders import strategies

        ctx.keys(e, _EVADER | set(strategies()), path)
        if "position" not in e:
            raise ctx.fail(f"{path}.position", "is missing (give [x, y])")
        strategy, motion = _motion(ctx, e, path, "evader")
        heading = ctx.number(e["heading"], f"{path}.heading") if "heading" in e else None
        try:
            evaders.append(
                Evader(
                    ctx.vec2(e["position"], f"{path}.position"),
                    motion,
                    heading,
                    ctx.number(e.get("speed", 0.0), f"{path}.speed"),
                    strategy,
                )
            )
        except MescError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
    obstacles = []
    for k, o in enumerate(_array(ctx, doc, "obstacles")):
        path = f"obstacles[{k}]"
        from .evaders import strategies

        ctx.keys(o, _OBSTACLE | set(strategies()), path)
        if "position" not in o:
            raise ctx.fail(f"{path}.position", "is missing (give [x, y])")
        strategy, motion = _motion(ctx, o, path, "obstacle")
        try:
            obstacles.append(
                Obstacle(
                    ctx.vec2(o["position"], f"{path}.position"),
                    ctx.number(o.get("radius", 1.0), f"{path}.radius", positive=True),
                    motion=motion,
                    strategy=strategy,
                )
            )
        except MescError as exc:
            raise ScenarioError(f"{source}: {exc}") from None
    al_t = ctx.keys(doc.get("allocation", {}), _ALLOCATION, "allocation")
    rule = ctx.text(al_t.get("rule", "fixed"), "allocation.rule")  # Allocation checks the value
    period = ctx.number(
        al_t.get("period", math.inf), "allocation.period", positive=True, allow_inf=True
    )
    imperfect: dict[str, Any] = {}
    for section, (cls, inf_ok) in IMPERFECTIONS.items():
        table = ctx.keys(doc.get(section, {}), {f.name for f in fields(cls)}, section)
        imperfect[section] = _params(ctx, cls, table, section, inf_ok)
    try:
        sc = Scenario(
            tuple(pursuers), tuple(evaders), tuple(obstacles), robot, autopilot, esc, sim,
            name=name, kind=kind, seed=seed, random=random, description=description,
            allocation=Allocation(rule, period), **imperfect,
        )  # fmt: skip
        sc.realize()  # the file's own draw must succeed (and pass the overlap checks)
    except MescError as exc:
        raise ScenarioError(f"{source}: {exc}") from None
    return sc


def loads(text: str, source: str = "<string>") -> Scenario:
    """Parse and validate scenario TOML text."""
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{source}: not valid TOML: {exc}") from None
    return parse_scenario(doc, source)


def read_text(path: str | Path, max_bytes: int = 1 << 24) -> str:
    """The text of a scenario file; a :class:`ScenarioError` if it is not UTF-8 text."""
    if "\x00" in str(path):
        raise ScenarioError(f"{str(path)!r}: a file name cannot contain a NUL character")
    try:
        with open(path, "rb") as fh:
            data = fh.read(max_bytes + 1)
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the scenario file ({exc.strerror})") from None
    if len(data) > max_bytes:
        raise ScenarioError(f"{path}: larger than {max_bytes} bytes, not a scenario file")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{path}: not a UTF-8 text file (byte 0x{data[exc.start]:02x} at offset "
            f"{exc.start}); save it as UTF-8"
        ) from None


def load_scenario(path: str | Path) -> Scenario:
    """Load and validate a scenario file (also a shipped name like ``"C1"``, see :func:`shipped`)."""
    p = Path(path)
    if not str(path).strip():
        raise ScenarioError("`scenario` must name a file, got an empty string")
    if "\x00" in str(path):
        raise ScenarioError(f"{str(path)!r}: a file name cannot contain a NUL character")
    name = shipped_name(path)
    if name is not None:
        return shipped(name)
    if not p.exists() and p.suffix == "" and len(p.parts) == 1:
        raise ScenarioError(_not_shipped(str(path)))
    return loads(read_text(p), str(path))


def written_kind(path: str | Path, settings: dict[str, Any] | None = None) -> str | None:
    """The controller kind as a scenario file (or a shipped name) writes it, ``--set
    controller.kind`` first: ``"mesc"`` where the scenario holds ``"modified"`` (the
    alias resolved); ``None`` if neither names one or the file cannot be read."""
    import tomllib

    if settings and "controller.kind" in settings:
        return str(settings["controller.kind"])
    name = shipped_name(path)
    try:
        doc = tomllib.loads(read_text(shipped_path(name) if name else path))
    except (ScenarioError, tomllib.TOMLDecodeError):
        return None
    kind = (
        doc.get("controller", {}).get("kind") if isinstance(doc.get("controller"), dict) else None
    )
    return kind if isinstance(kind, str) else None


def shipped_name(path: str | Path) -> str | None:
    """The shipped scenario that ``path`` names, where no such file exists: the name
    itself, or the one shipped name it matches ignoring case (``"c1"``: ``"C1"``)."""
    text = str(path)
    if Path(text).exists() or Path(text).suffix or len(Path(text).parts) != 1:
        return None
    names = shipped_names()
    if text in names:
        return text
    folded = [n for n in names if n.casefold() == text.casefold()]
    return folded[0] if len(folded) == 1 else None


def _not_shipped(text: str) -> str:
    import difflib

    names = shipped_names()
    folded = {n.casefold(): n for n in names}
    close = [folded[c] for c in difflib.get_close_matches(text.casefold(), folded, 2, 0.5)]
    hint = f"; did you mean {' or '.join(close)}?" if close else ""
    return f"{text}: no such file, and not a shipped scenario (shipped: {', '.join(names)}){hint}"


def _setting_path(key: str) -> list[str | int]:
    """``"pursuers[1].position"`` -> ``["pursuers", 1, "position"]``."""
    parts: list[str | int] = []
    for seg in key.split("."):
        name, _, rest = seg.partition("[")
        if not name and not parts:
            raise ScenarioError(f"`--set {key}`: the key must start with a name")
        if name:
            parts.append(name)
        while rest:
            idx, close, rest = rest.partition("]")
            if not close or not idx.isdigit() or (rest and not rest.startswith("[")):
                raise ScenarioError(f"`--set {key}`: expected NAME[INDEX], got {seg!r}")
            parts.append(int(idx))
            rest = rest[1:]
    if any(p == "" for p in parts):
        raise ScenarioError(f"`--set {key}`: empty name in the key")
    return parts


def refuse_tune_table(path: str | Path, command: str) -> None:
    """Refuse a scenario file with a ``[tune]`` table in ``command`` (``mesc run``,
    ``mesc sweep``): it asks for a study, which ``mesc tune`` runs."""
    import tomllib

    p = Path(path)
    if not p.is_file():
        return
    try:
        doc = tomllib.loads(read_text(p))
    except (tomllib.TOMLDecodeError, ScenarioError):
        return  # the scenario's own reading says what is wrong
    if "tune" in doc:
        raise ScenarioError(
            f"{path}: `tune`: the file asks for a study, which `mesc tune {path} --out DIR` "
            f"runs; `{command}` runs a scenario without a [tune] table (a study's best.toml)"
        )


def with_settings(sc: Scenario, settings: dict[str, Any]) -> Scenario:
    """``sc`` with any of its fields changed, validated as a scenario file is.

    Keys are paths into the scenario's TOML document: ``"simulation.duration"``,
    ``"controller.k_at"``, ``"pursuers[1].position"``, ``"name"``.  An unknown key is an
    error with a suggestion of the closest known one.
    """
    doc = to_document(sc)
    for key, value in settings.items():
        parts = _setting_path(key)
        if parts[0] in ("sweep", "tune"):
            raise ScenarioError(f"`--set {key}`: the [{parts[0]}] table is read from the file only")
        node: Any = doc
        for depth, part in enumerate(parts[:-1]):
            here = ".".join(str(p) for p in parts[: depth + 1])
            nxt = parts[depth + 1]
            if isinstance(part, int):
                if not isinstance(node, list) or part >= len(node):
                    size = len(node) if isinstance(node, list) else 0
                    raise ScenarioError(
                        f"`--set {key}`: there is no `{here}` (the scenario has {size})"
                    )
                node = node[part]
                continue
            if not isinstance(node, dict):
                raise ScenarioError(f"`--set {key}`: `{here}` is not a table")
            if part not in node:
                node[part] = [] if isinstance(nxt, int) else {}
            node = node[part]
        last = parts[-1]
        if isinstance(last, int):
            if not isinstance(node, list) or last >= len(node):
                raise ScenarioError(f"`--set {key}`: no element {last} to set")
            node[last] = value
        elif not isinstance(node, dict):
            raise ScenarioError(f"`--set {key}`: the parent of `{last}` is not a table")
        else:
            node[last] = value
    try:
        return parse_scenario(doc, "--set")
    except ScenarioError as exc:
        raise ScenarioError(str(exc)) from None


def _motion_rows(mover, static_ok: bool = False) -> dict:
    """A mover's schedule and strategy as file rows (inverse of :func:`_motion`)."""
    from dataclasses import asdict

    from .evaders import strategy_of

    row: dict[str, Any] = {}
    strategy = strategy_of(mover.strategy)
    m = mover.motion
    if strategy is None or strategy.uses_motion:
        if len(m.times) == 1 and m.times[0] == 0.0:
            if not (static_ok and m.velocities[0] == (0.0, 0.0)):
                row["velocity"] = list(m.velocities[0])
        else:
            row["schedule"] = [[t, *v] for t, v in zip(m.times, m.velocities, strict=True)]
    if strategy is not None:
        table = asdict(mover.strategy)
        for key, value in table.items():
            if isinstance(value, (tuple, list)):
                table[key] = [list(v) if isinstance(v, (tuple, list)) else v for v in value]
        row[strategy.name] = table
    return row


def to_document(sc: Scenario) -> dict:
    """The TOML document (a dict) of a scenario; ``parse_scenario`` inverts it."""
    doc: dict[str, Any] = {"name": sc.name, "kind": sc.kind}
    if sc.description:
        doc["description"] = sc.description
    doc["simulation"] = {**sc.simulation.to_dict(), "seed": sc.seed}
    doc["robot"] = sc.robot.to_dict()
    from .controllers import file_name

    ctl = sc.controller.to_dict()
    ctl["kind"] = file_name(ctl["kind"])
    doc["controller"] = {**ctl, **sc.autopilot.to_dict()}
    doc["pursuers"] = [
        {"position": list(p.position), "heading": p.heading, "speed": p.speed, "target": p.target}
        for p in sc.pursuers
    ]
    doc["evaders"] = [
        {"position": list(e.position), "heading": e.heading, "speed": e.speed, **_motion_rows(e)}
        for e in sc.evaders
    ]
    if sc.obstacles:
        doc["obstacles"] = [
            {"position": list(o.position), "radius": o.radius, **_motion_rows(o, static_ok=True)}
            for o in sc.obstacles
        ]
    if sc.allocation != Allocation():
        doc["allocation"] = {"rule": sc.allocation.rule, "period": sc.allocation.period}
    for section, (cls, _) in IMPERFECTIONS.items():
        if getattr(sc, section) != cls():  # all off: no table (as before they existed)
            doc[section] = getattr(sc, section).to_dict()
    if sc.random is not None:
        r = sc.random
        rt: dict[str, Any] = {
            "pursuers": list(r.pursuers),
            "obstacles": r.obstacles,
            "obstacle_radius": r.obstacle_radius,
            "min_separation": r.min_separation,
            "max_tries": r.max_tries,
        }
        if r.pursuer_box is not None:
            rt["pursuer_box"] = [list(r.pursuer_box[0]), list(r.pursuer_box[1])]
        if r.obstacle_box is not None:
            rt["obstacle_box"] = [list(r.obstacle_box[0]), list(r.obstacle_box[1])]
        doc["random"] = rt
    return doc


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)  # JSON string escapes are valid TOML basic strings
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):  # an inline table
        return "{ " + ", ".join(f"{k} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def _toml_table(table: dict) -> list[str]:
    return [f"{k} = {_toml_value(v)}" for k, v in table.items()]


def dumps(sc: Scenario) -> str:
    """Scenario as TOML text (round-trips through :func:`loads`)."""
    doc = to_document(sc)
    lines = _toml_table({k: v for k, v in doc.items() if not isinstance(v, (dict, list))})
    for key, value in doc.items():
        if isinstance(value, dict):
            lines += ["", f"[{key}]", *_toml_table(value)]
        elif isinstance(value, list):
            for row in value:
                lines += ["", f"[[{key}]]", *_toml_table(row)]
    return "\n".join(lines) + "\n"


def dump_scenario(sc: Scenario, path: str | Path) -> None:
    """Write a scenario file."""
    Path(path).write_text(dumps(sc), encoding="utf-8")


def shipped_names() -> list[str]:
    """Names of the scenario files shipped inside the package (the paper's experiments...)."""
    folder = resources.files("mesc") / "scenarios"
    return sorted(p.name[:-5] for p in folder.iterdir() if p.name.endswith(".toml"))


def shipped_path(name: str) -> Path:
    """Path of a shipped scenario file."""
    if name not in shipped_names():
        raise ScenarioError(
            f"`scenario` must be one of the shipped scenarios {', '.join(shipped_names())}, got {name!r}"
        )
    return Path(str(resources.files("mesc") / "scenarios" / f"{name}.toml"))


def shipped(name: str) -> Scenario:
    """Load a shipped scenario by name (``"A"``, ``"B_standard"``, ``"C1"``, ...)."""
    return load_scenario(shipped_path(name))
