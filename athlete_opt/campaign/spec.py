"""The campaign specification: which scenarios, which seeds, which executive options.

A spec is the product of its scenarios and its seeds; every (scenario, seed) pair is one
closed-loop run. It is checked completely before anything runs: an unknown scenario name, an
unknown scenario, executive or simulator option, a malformed seed list or a missing terrain file
raise :class:`~athlete_opt.errors.InvalidInput` (or :class:`~athlete_opt.errors.UnknownName`)
with a one-line message. Option *values* are checked by the builders themselves, in the run:
a bad value makes that run's row an error, and the other runs go on.

JSON form::

    {
      "name": "boulders-short",                       # optional, for reports
      "scenarios": [
        {"name": "boulder_field", "params": {"length": 2.0}, "label": "short field"},
        {"name": "terrain", "params": {"path": "site.npz", "start": [0, 0, 0], "goal": [8, 1]}}
      ],
      "seeds": [0, 1, 2],                             # or an int N: seeds 0 .. N-1
      "executive": {"plan_trajectories": false},      # keyword arguments of Executive
      "sim": {"dt": 0.002}                            # keyword arguments of Simulator
    }

Scenario names are the builders of :mod:`athlete_opt.scenarios` (``ledge``, ``boulder_field``,
``base_camp``, ...) plus ``terrain``: a terrain saved with :meth:`Terrain.save` (``path``,
relative to the spec file), a ``start`` pose ``[x, y, yaw]`` [m, m, rad] and a ``goal``
``[x, y]`` [m] in the world frame, either given in ``params`` or stored in the terrain's
``start`` / ``goal`` features, and optionally a ``satellite`` terrain file for the route.
"""

from __future__ import annotations

import hashlib
import inspect
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from athlete_opt.errors import InvalidInput, UnknownName

__all__ = ["CampaignSpec", "RunSpec", "ScenarioSpec", "load_spec", "scenario_builders"]

#: the scenario name of a terrain file with a start and a goal
TERRAIN = "terrain"
#: Executive / Simulator arguments a spec cannot set (objects, not JSON; or set per run)
_EXECUTIVE_RESERVED = {"self", "robot", "sim", "operator", "log_path", "progress", "memory"}
_SIM_RESERVED = {"self", "robot", "terrain", "seed"}
_TOP_KEYS = ("name", "scenarios", "seeds", "executive", "sim")
_SCENARIO_KEYS = ("name", "params", "label")
_TERRAIN_KEYS = ("path", "start", "goal", "satellite")


def scenario_builders() -> dict[str, Any]:
    """The scenario builders of :mod:`athlete_opt.scenarios`, by name."""
    from athlete_opt import scenarios

    out = {}
    for name in getattr(scenarios, "__all__", []):
        fn = getattr(scenarios, name, None)
        if not inspect.isfunction(fn):
            continue
        ret = inspect.signature(fn).return_annotation
        if ret in ("Scenario", scenarios.Scenario):
            out[name] = fn
    return out


def _keywords(fn: Any, reserved: set[str]) -> list[str]:
    """The keyword arguments of ``fn`` a JSON spec may set."""
    params = inspect.signature(fn).parameters.values()
    return sorted(
        p.name
        for p in params
        if p.name not in reserved and p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY)
    )


def _check_keys(what: str, given: dict[str, Any], valid: list[str] | tuple[str, ...]) -> None:
    for key in given:
        if key not in valid:
            raise UnknownName(what, key, list(valid))


def _canonical(value: Any) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"))


@dataclass(frozen=True)
class ScenarioSpec:
    """One scenario of a campaign.

    Attributes:
        name: a builder of :mod:`athlete_opt.scenarios`, or ``terrain``.
        params: the builder's keyword arguments (JSON values); for ``terrain``: ``path``,
            ``start``, ``goal`` and optionally ``satellite`` (paths already resolved).
        label: how reports name it (default: the name and its parameters).
    """

    name: str
    params: dict[str, Any] = field(default_factory=dict)
    label: str = ""

    @property
    def key(self) -> str:
        """The label, or ``name(k=v, ...)`` from the parameters."""
        if self.label:
            return self.label
        if not self.params:
            return self.name
        shown = ", ".join(f"{k}={self.params[k]}" for k in sorted(self.params))
        return f"{self.name}({shown})"

    @property
    def takes_seed(self) -> bool:
        """True when the builder has a ``seed`` argument (the run's seed goes to it)."""
        if self.name == TERRAIN:
            return False
        return "seed" in inspect.signature(scenario_builders()[self.name]).parameters


@dataclass(frozen=True)
class RunSpec:
    """One closed-loop run: a scenario and a seed (plus the campaign's options).

    Attributes:
        scenario: the scenario.
        seed: the simulator's seed, and the builder's when it takes one.
        executive: keyword arguments of :class:`~athlete_opt.executive.Executive`.
        sim: keyword arguments of :class:`~athlete_opt.sim.Simulator`.
    """

    scenario: ScenarioSpec
    seed: int
    executive: dict[str, Any] = field(default_factory=dict)
    sim: dict[str, Any] = field(default_factory=dict)

    @property
    def run_id(self) -> str:
        """Stable id of the run: a hash of the scenario name, its parameters and the seed."""
        text = _canonical([self.scenario.name, self.scenario.params, self.seed])
        return hashlib.sha1(text.encode()).hexdigest()[:12]


@dataclass(frozen=True)
class CampaignSpec:
    """A checked campaign: scenarios x seeds, with the executive's and simulator's options.

    Attributes:
        scenarios: the scenarios.
        seeds: the seeds (each scenario runs once per seed).
        executive: keyword arguments of :class:`~athlete_opt.executive.Executive`
            (``plan_trajectories``, ``margin``, ``max_cycles``, ...).
        sim: keyword arguments of :class:`~athlete_opt.sim.Simulator` (``dt``, ...).
        name: a name for reports.
    """

    scenarios: tuple[ScenarioSpec, ...]
    seeds: tuple[int, ...]
    executive: dict[str, Any] = field(default_factory=dict)
    sim: dict[str, Any] = field(default_factory=dict)
    name: str = "campaign"

    @classmethod
    def from_dict(cls, data: Any, base: str | Path | None = None) -> CampaignSpec:
        """Check a JSON-like spec and build it.

        Args:
            data: the spec (see the module docstring).
            base: folder that relative terrain paths are relative to (default: the cwd).

        Raises:
            InvalidInput: a malformed spec (the message says what to change).
            UnknownName: an unknown key, scenario name or option (the message lists the valid
                ones).
        """
        if not isinstance(data, dict):
            raise InvalidInput(f"a campaign spec is a JSON object, got {type(data).__name__}")
        _check_keys("spec key", data, _TOP_KEYS)
        if "scenarios" not in data or "seeds" not in data:
            raise InvalidInput("a campaign spec needs 'scenarios' and 'seeds'")
        base = Path(base) if base is not None else Path.cwd()
        scen = data["scenarios"]
        if not isinstance(scen, list) or not scen:
            raise InvalidInput("'scenarios' must be a non-empty list of {name, params} objects")
        scenarios = tuple(_scenario(i, s, base) for i, s in enumerate(scen))
        keys = [s.key for s in scenarios]
        dup = sorted({k for k in keys if keys.count(k) > 1})
        if dup:
            raise InvalidInput(f"scenario {dup[0]!r} appears twice: give each a distinct 'label'")
        seeds = _seeds(data["seeds"])
        executive = _options("executive", data.get("executive", {}), _executive_keywords())
        sim = _options("sim", data.get("sim", {}), _sim_keywords())
        name = data.get("name", "campaign")
        if not isinstance(name, str) or not name:
            raise InvalidInput(f"'name' must be a non-empty string, got {name!r}")
        return cls(scenarios, seeds, executive, sim, name)

    def runs(self) -> list[RunSpec]:
        """Every run of the campaign, scenario-major, in seed order."""
        return [
            RunSpec(s, seed, dict(self.executive), dict(self.sim))
            for s in self.scenarios
            for seed in self.seeds
        ]

    def to_dict(self) -> dict[str, Any]:
        """JSON-safe form (terrain paths absolute); ``from_dict`` reads it back."""
        return {
            "name": self.name,
            "scenarios": [
                {"name": s.name, "params": s.params, **({"label": s.label} if s.label else {})}
                for s in self.scenarios
            ],
            "seeds": list(self.seeds),
            "executive": self.executive,
            "sim": self.sim,
        }


def _executive_keywords() -> list[str]:
    from athlete_opt.executive import Executive

    return _keywords(Executive.__init__, _EXECUTIVE_RESERVED)


def _sim_keywords() -> list[str]:
    from athlete_opt.sim import Simulator

    # only the plain-number arguments (faults, gains, cameras ... are objects)
    params = inspect.signature(Simulator.__init__).parameters
    return [
        k
        for k in _keywords(Simulator.__init__, _SIM_RESERVED)
        if isinstance(params[k].default, (int, float, bool, str))
    ]


def _options(what: str, given: Any, valid: list[str]) -> dict[str, Any]:
    if not isinstance(given, dict):
        raise InvalidInput(f"'{what}' must be an object of keyword arguments, got {given!r}")
    _check_keys(f"{what} option", given, valid)
    for key, value in given.items():
        if not isinstance(value, (int, float, bool, str, type(None), list)):
            raise InvalidInput(f"{what} option {key!r} must be a JSON value, got {value!r}")
    return dict(given)


def _seeds(seeds: Any) -> tuple[int, ...]:
    if isinstance(seeds, int) and not isinstance(seeds, bool):
        if seeds < 1:
            raise InvalidInput(f"'seeds' as a count must be >= 1, got {seeds}")
        return tuple(range(seeds))
    if not isinstance(seeds, list) or not seeds:
        raise InvalidInput(
            f"'seeds' must be a non-empty list of integers or a count, got {seeds!r}"
        )
    for s in seeds:
        if isinstance(s, bool) or not isinstance(s, int) or s < 0:
            raise InvalidInput(f"every seed must be an integer >= 0, got {s!r}")
    if len(set(seeds)) != len(seeds):
        raise InvalidInput(f"'seeds' lists a seed twice: {seeds}")
    return tuple(seeds)


def _scenario(i: int, entry: Any, base: Path) -> ScenarioSpec:
    if not isinstance(entry, dict) or "name" not in entry:
        raise InvalidInput(f"scenarios[{i}] must be an object with a 'name', got {entry!r}")
    _check_keys(f"scenarios[{i}] key", entry, _SCENARIO_KEYS)
    name, params = entry["name"], entry.get("params", {})
    label = entry.get("label", "")
    if not isinstance(params, dict):
        raise InvalidInput(f"scenarios[{i}].params must be an object, got {params!r}")
    if not isinstance(label, str):
        raise InvalidInput(f"scenarios[{i}].label must be a string, got {label!r}")
    builders = scenario_builders()
    if name == TERRAIN:
        return ScenarioSpec(name, _terrain_params(i, params, base), label)
    if name not in builders:
        raise UnknownName("scenario", name, [*sorted(builders), TERRAIN])
    fn = builders[name]
    if "seed" in params:
        raise InvalidInput(f"scenarios[{i}] ({name}): give seeds in 'seeds', not in params")
    _check_keys(f"{name} option", params, _keywords(fn, {"seed"}))
    for key, value in params.items():
        if not isinstance(value, (int, float, bool, str, list, type(None))):
            raise InvalidInput(f"{name} option {key!r} must be a JSON value, got {value!r}")
    return ScenarioSpec(name, dict(params), label)


def _terrain_params(i: int, params: dict[str, Any], base: Path) -> dict[str, Any]:
    from athlete_opt.terrain import Terrain

    _check_keys("terrain option", params, _TERRAIN_KEYS)
    if "path" not in params:
        raise InvalidInput(f"scenarios[{i}] (terrain) needs params.path: a terrain .npz file")
    out: dict[str, Any] = {}
    for key in ("path", "satellite"):
        if key in params:
            p = Path(params[key])
            p = p if p.is_absolute() else (base / p)
            if not p.is_file():
                raise InvalidInput(f"scenarios[{i}] (terrain): {key} file {str(p)!r} not found")
            out[key] = str(p.resolve())
    terrain = Terrain.load(out["path"])
    features = terrain.features
    for key, n in (("start", 3), ("goal", 2)):
        value = params.get(key, features.get(key))
        if value is None:
            raise InvalidInput(
                f"scenarios[{i}] (terrain): give params.{key} ({n} numbers) or store a "
                f"{key!r} feature in {out['path']}"
            )
        try:
            vec = [float(v) for v in value]
        except (TypeError, ValueError):
            raise InvalidInput(
                f"scenarios[{i}] (terrain): {key} must be {n} numbers, got {value!r}"
            ) from None
        if len(vec) != n or not all(math.isfinite(v) for v in vec):
            raise InvalidInput(f"scenarios[{i}] (terrain): {key} must be {n} finite numbers")
        out[key] = vec
    return out


def load_spec(path: str | Path) -> CampaignSpec:
    """Read and check a spec file (JSON); terrain paths are relative to its folder.

    Raises:
        InvalidInput: the file is missing, not JSON, or not a valid spec.
    """
    p = Path(path)
    if not p.is_file():
        raise InvalidInput(f"campaign spec {str(p)!r} not found")
    try:
        data = json.loads(p.read_text())
    except json.JSONDecodeError as exc:
        raise InvalidInput(f"{p}: not valid JSON ({exc})") from None
    return CampaignSpec.from_dict(data, base=p.parent)
