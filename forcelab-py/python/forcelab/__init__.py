"""ForceLab from Python: force-tracking impedance control on a robot arm.

The same code as the ``forcelab`` command line (the native module ``forcelab._forcelab``,
built from the Rust workspace with maturin), with numpy arrays in and out:

>>> import forcelab
>>> s = forcelab.Scenario.load("builtin:paper-crack-integral")
>>> s.set("controller.gamma", 0.2)          # any ``--set`` name
>>> trace = forcelab.run(s)
>>> trace["force_n"]                        # a numpy array per trace column
>>> trace.metrics["rms_error_moving_n"]

``sweep``, ``tune``, ``stability`` and ``fit`` are the CLI's commands of those names; ``Controller`` is
the tuned controller for a control loop (a robot's, or another simulator's) and ``Plant`` the
simulator's plant for a loop that puts a controller around it. Long calls release the GIL and
stop on Ctrl-C (``KeyboardInterrupt``). docs/python.md in the repository says more.
"""

from __future__ import annotations

import json
import os
from typing import Dict, Iterable, List, Mapping, Optional, Sequence, Tuple, Union

import numpy as np

from ._forcelab import (
    Controller,
    ForceLabError,
    NativeTrace,
    Plant,
    Scenario,
    SimulationError,
    __version__,
)
from . import _forcelab

__all__ = [
    "Controller",
    "ForceLabError",
    "Plant",
    "Scenario",
    "SimulationError",
    "Trace",
    "fit",
    "run",
    "stability",
    "sweep",
    "tune",
    "__version__",
]

ScenarioLike = Union[Scenario, str, "os.PathLike[str]"]


def _scenario(scenario: ScenarioLike) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    return Scenario.load(scenario)


class Trace:
    """A run's record: one numpy array per column (the names of ``forcelab run --csv``),
    made when first read, its metrics, and why it stopped early (``error``, None when it ran
    to the end)."""

    def __init__(self, native: "_forcelab.NativeTrace") -> None:
        self._native = native
        self._arrays: Dict[str, np.ndarray] = {}
        self.metrics: Dict[str, Optional[float]] = json.loads(native.metrics_json)
        self.error: Optional[str] = native.error
        self.scenario: str = native.scenario
        self.dof: int = native.dof

    def __getitem__(self, name: str) -> np.ndarray:
        array = self._arrays.get(name)
        if array is None:
            array = self._native.column(name)
            self._arrays[name] = array
        return array

    def __contains__(self, name: object) -> bool:
        return name in self._native.names

    def __len__(self) -> int:
        return len(self._native)

    @property
    def names(self) -> List[str]:
        """The column names, in the CSV's order."""
        return self._native.names

    @property
    def columns(self) -> Dict[str, np.ndarray]:
        """Every column by name (each made once)."""
        return {name: self[name] for name in self.names}

    def joint(self, prefix: str) -> np.ndarray:
        """The per-joint columns ``tau``, ``w_hat``, ``w_true`` or ``q`` as a (rows, dof) array."""
        unit = "rad" if prefix == "q" else "n_m"
        return np.stack([self[f"{prefix}_{j}_{unit}"] for j in range(self.dof)], axis=1)

    def __repr__(self) -> str:
        state = "complete" if self.error is None else f"stopped: {self.error}"
        return f"Trace({self.scenario!r}, {len(self)} rows, {state})"


def run(scenario: ScenarioLike, check: bool = True) -> Trace:
    """Runs the scenario to its end (``forcelab run``). A run that stops early (divergence, a
    runaway force) raises SimulationError; with ``check=False`` it returns the trace up to
    there, with the reason in ``Trace.error``."""
    trace = Trace(_forcelab.run(_scenario(scenario)))
    if check and trace.error is not None:
        raise SimulationError(trace.error)
    return trace


def sweep(
    scenario: ScenarioLike,
    grid: Mapping[str, Iterable[float]],
    jobs: Optional[int] = None,
) -> Dict[str, Union[np.ndarray, list]]:
    """Runs every point of a grid in parallel (``forcelab sweep``): ``grid`` maps ``--set``
    names to their values; the first name varies slowest. Returns the results by column:
    ``index``, one array per grid name, ``status`` (stable, bouncing, diverged, invalid), the
    metrics (NaN where a run gave none) and ``message``; deterministic for any ``jobs``."""
    axes = [(name, [float(v) for v in values]) for name, values in grid.items()]
    return _forcelab.sweep(_scenario(scenario), axes, jobs)


def stability(scenario: ScenarioLike) -> dict:
    """The stability analysis (``forcelab stability --json``): the continuous and small-signal
    gamma bounds, the bouncing boundary, and the force-axis model along the path."""
    return json.loads(_forcelab.stability(_scenario(scenario)))


def fit(
    log: Union[str, "os.PathLike[str]"],
    scenario: ScenarioLike,
    map: Optional[Mapping[str, str]] = None,
    wrench_frame: Optional[str] = None,
    joint_topic: Optional[str] = None,
    wrench_topic: Optional[str] = None,
    fix: Sequence[str] = (),
    max_delay_ms: float = 20.0,
    contact_threshold_n: float = 2.0,
    rate_cutoff_hz: float = 200.0,
    out: Optional[Union[str, "os.PathLike[str]"]] = None,
    equation_error_only: bool = False,
) -> dict:
    """Fits the prior ``scenario`` (as written: no values set on it) to a log of the robot
    (``forcelab fit``): a CSV (or a ForceLab trace) or a ROS 2 bag (``.mcap``). Returns the
    ``--json`` report (``parameters``: name, value, std, prior, identifiable, unit, note;
    ``correlation``, ``residual``, ``lag_s``) with ``fitted_scenario``, the prior's text with the
    fitted values, which ``out`` also writes. ``map`` gives other column names (channel ->
    column); the other options are the CLI's (``equation_error_only``: ``--equation-error-only``,
    no output-error refinement). docs/fitting.md says what each parameter needs."""
    report, fitted = _forcelab.fit(
        _scenario(scenario),
        os.fspath(log),
        list((map or {}).items()),
        wrench_frame,
        joint_topic,
        wrench_topic,
        list(fix),
        max_delay_ms * 1e-3,
        contact_threshold_n,
        rate_cutoff_hz,
        equation_error_only,
    )
    result = json.loads(report)
    result["fitted_scenario"] = fitted
    if out is not None:
        with open(out, "w") as f:
            f.write(fitted)
    return result


Range = Union[Tuple[float, float], Tuple[float, float, str]]


def tune(
    scenario: ScenarioLike,
    vary: Mapping[str, Range],
    objective: str = "rms",
    require: Sequence[str] = (),
    margin: Optional[float] = None,
    stiffness_range: Optional[Tuple[float, float]] = None,
    robust: Optional[Mapping[str, Tuple[float, float]]] = None,
    robust_samples: int = 6,
    aggregate: str = "worst",
    method: str = "nelder-mead",
    max_points: int = 400,
    particles: int = 6,
    seed: int = 1,
    jobs: Optional[int] = None,
    tolerance: float = 1e-3,
    patience: Optional[int] = None,
) -> dict:
    """Searches the named parameters (``forcelab tune``): ``vary`` maps names to (low, high) or
    (low, high, "log"). The search starts from the scenario's own values (its first record) and
    ends when the best falls by less than ``tolerance`` of itself over the last ``patience``
    points (default 10 (d + 1)), or at ``max_points``. Returns ``best`` (values, objective, or
    None when no point was acceptable), ``own`` (the scenario's own values judged the same way),
    ``ending`` and ``converged``, and every evaluated point in ``records``. Apply the best with
    ``scenario.set(name, value)``."""
    texts = []
    for name, r in vary.items():
        if len(r) == 3:
            texts.append(f"{name}={r[0]}:{r[1]}:{r[2]}")
        elif len(r) == 2:
            texts.append(f"{name}={r[0]}:{r[1]}")
        else:
            raise ValueError(f"vary {name}: expected (low, high) or (low, high, 'log'), got {r!r}")
    robust_list = [(n, float(lo), float(hi)) for n, (lo, hi) in (robust or {}).items()]
    return json.loads(
        _forcelab.tune(
            _scenario(scenario),
            texts,
            objective,
            list(require),
            margin,
            stiffness_range,
            robust_list,
            robust_samples,
            aggregate,
            method,
            max_points,
            particles,
            seed,
            jobs,
            tolerance,
            patience or 0,
        )
    )
