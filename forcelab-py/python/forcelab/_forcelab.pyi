"""Type stubs of the native module (forcelab-py/src/lib.rs); forcelab/__init__.py wraps it."""

import os
from typing import Dict, List, Optional, Sequence, Tuple, Union

import numpy as np
import numpy.typing as npt

__version__: str

Floats = Union[npt.NDArray[np.float64], Sequence[float]]

class ForceLabError(Exception):
    """A scenario, a parameter or a file that ForceLab refuses (the message names it)."""

class SimulationError(ForceLabError):
    """A run that stopped: when, where and why."""

class Scenario:
    """A scenario (a TOML file, a tuned TOML, or builtin:NAME) with parameters set by name."""

    @staticmethod
    def load(source: Union[str, os.PathLike[str]]) -> "Scenario": ...
    @staticmethod
    def builtins() -> List[str]: ...
    def set(self, name: str, value: float) -> None: ...
    def copy(self) -> "Scenario": ...
    @property
    def overrides(self) -> List[Tuple[str, float]]: ...
    @property
    def name(self) -> str: ...
    @property
    def source(self) -> str: ...
    @property
    def text(self) -> str: ...
    @property
    def duration_s(self) -> float: ...
    @property
    def joint_names(self) -> List[str]: ...

class Controller:
    """The scenario's real-time controller (forcelab-control's RtController)."""

    def __init__(
        self,
        source: Union[Scenario, str, os.PathLike[str]],
        urdf: Optional[Union[str, os.PathLike[str]]] = None,
        on_fault: str = "hold",
        period_tolerance: float = 0.5,
    ) -> None: ...
    def step(
        self,
        t: float,
        q: Floats,
        qd: Optional[Floats],
        wrench: Floats,
        out: Optional[npt.NDArray[np.float64]] = None,
    ) -> npt.NDArray[np.float64]: ...
    def reset(self, q: Optional[Floats] = None) -> None: ...
    def set_force_desired(self, force_n: float) -> None: ...
    @property
    def status(self) -> str: ...
    @property
    def status_message(self) -> str: ...
    @property
    def faults(self) -> int: ...
    @property
    def dof(self) -> int: ...
    @property
    def dt_secs(self) -> float: ...
    @property
    def start_q(self) -> npt.NDArray[np.float64]: ...
    @property
    def torques(self) -> npt.NDArray[np.float64]: ...
    @property
    def integral_n(self) -> float: ...
    @property
    def in_contact(self) -> bool: ...
    @property
    def w_hat(self) -> npt.NDArray[np.float64]: ...
    @property
    def force_n(self) -> float: ...

class NativeTrace:
    """A run's record as the simulator keeps it; forcelab.Trace wraps it."""

    @property
    def names(self) -> List[str]: ...
    def column(self, name: str) -> npt.NDArray[np.float64]: ...
    def __len__(self) -> int: ...
    @property
    def dof(self) -> int: ...
    @property
    def metrics_json(self) -> str: ...
    @property
    def error(self) -> Optional[str]: ...
    @property
    def scenario(self) -> str: ...

class Plant:
    """The simulator's plant without its controller: sense(), then actuate(controller)."""

    def __init__(self, scenario: Scenario) -> None: ...
    @property
    def finished(self) -> bool: ...
    def sense(self) -> Tuple[float, npt.NDArray[np.float64], npt.NDArray[np.float64]]: ...
    def actuate(self, controller: Controller) -> None: ...
    def trace(self) -> NativeTrace: ...

def run(scenario: Scenario) -> NativeTrace: ...
def sweep(
    scenario: Scenario, axes: List[Tuple[str, List[float]]], jobs: Optional[int] = None
) -> Dict[str, object]: ...
def stability(scenario: Scenario) -> str: ...
def fit(
    scenario: Scenario,
    log: Union[str, "os.PathLike[str]"],
    map: List[Tuple[str, str]],
    wrench_frame: Optional[str],
    joint_topic: Optional[str],
    wrench_topic: Optional[str],
    fix: List[str],
    max_delay_s: float,
    contact_threshold_n: float,
    rate_cutoff_hz: float,
    equation_error_only: bool,
) -> Tuple[str, str]: ...
def tune(
    scenario: Scenario,
    vary: List[str],
    objective: str,
    require: List[str],
    margin: Optional[float],
    stiffness_range: Optional[Tuple[float, float]],
    robust: List[Tuple[str, float, float]],
    robust_samples: int,
    aggregate: str,
    method: str,
    max_points: int,
    particles: int,
    seed: int,
    jobs: Optional[int],
    tolerance: float,
    patience: int,
) -> str: ...
