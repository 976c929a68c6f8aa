"""Type stubs of the native module (shepherd._shepherd): conversions and library calls only."""

import os
from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union, final

__all__ = [
    "__version__",
    "cli_main",
    "read_run",
    "PROGRESS_EVERY",
    "STOP_REASONS",
    "ConfigError",
    "SimulationError",
    "OutputError",
    "StudyError",
    "Experiment",
    "Episodes",
    "render_frame",
    "obs_rows",
    "load",
    "register_controller",
    "controllers",
    "run_sweep",
    "run_compare",
    "info_keys",
    "assignment",
    "TARGET_REACHED",
    "COLLISION",
]

__version__: str
TARGET_REACHED: str
COLLISION: str

class ConfigError(ValueError):
    key: Optional[str]

class SimulationError(RuntimeError):
    time: float

class OutputError(OSError):
    path: Optional[str]
class StudyError(RuntimeError): ...

@final
class Experiment:
    @property
    def name(self) -> str: ...
    @property
    def n_sheep(self) -> int: ...
    @property
    def n_shepherds(self) -> int: ...
    @property
    def n_targets(self) -> int: ...
    @property
    def warnings(self) -> List[str]: ...
    def to_toml(self) -> str: ...
    def config(self) -> Dict[str, Any]: ...
    def with_set(self, set: Union[Dict[str, Any], str, Sequence[str]]) -> "Experiment": ...
    def run(
        self,
        controller: Any = ...,
        out: Optional[str] = ...,
        csv: bool = ...,
        rrd: bool = ...,
        mcap: bool = ...,
        force: bool = ...,
        states: bool = ...,
        max_wall: Optional[float] = ...,
        progress: Optional[float] = ...,
    ) -> Tuple[Dict[str, Any], Dict[str, Any], List[str], Optional[str]]: ...

PROGRESS_EVERY: float

def obs_rows(obs: str, n_sheep: int, n_shepherds: int, n_targets: int, agents: bool = ...,
             sensing_radius: Optional[float] = ...) -> int: ...
#: Every stop reason: {"failure": bool, "complete": bool, "ends_episode": "terminated" | "truncated"}.
STOP_REASONS: Dict[str, Dict[str, Any]]

def load(
    path: Optional[str] = ..., set: Union[Dict[str, Any], str, Sequence[str], None] = ...
) -> Experiment: ...
def register_controller(
    name: str,
    factory: Callable[..., Callable[..., Sequence[float]]],
    params: List[Tuple[str, float, str]],
    swarm: bool = ...,
    describe: str = ...,
    fingerprint: Optional[Callable[[], str]] = ...,
    team: bool = ...,
    replace: bool = ...,
) -> None: ...
def controllers() -> List[Tuple[str, str, List[Tuple[str, float, str]]]]: ...
def run_sweep(
    path: Optional[str] = ...,
    set: Union[Dict[str, Any], str, Sequence[str], None] = ...,
    jobs: Optional[int] = ...,
    out: Optional[str] = ...,
    record_failures: int = ...,
    progress: Optional[float] = ...,
    fresh: bool = ...,
    adaptive: Optional[Dict[str, Any]] = ...,
    warn: Optional[Callable[[str], Any]] = ...,
) -> Tuple[str, List[str], List[str], List[Dict[str, Any]], List[Dict[str, Any]]]: ...
def run_compare(
    experiment: Experiment,
    integrators: Optional[List[str]] = ...,
    tol: Optional[List[float]] = ...,
    dts: Optional[List[float]] = ...,
    atol_factor: Optional[float] = ...,
    dynamics: Optional[List[str]] = ...,
    reference: Optional[str] = ...,
    seeds: Optional[str] = ...,
    repeats: Optional[int] = ...,
    norm: Optional[str] = ...,
    max_wall: Optional[float] = ...,
    out: Optional[str] = ...,
    rrd: bool = ...,
    jobs: Optional[int] = ...,
    controller: Any = ...,
    progress: Optional[float] = ...,
    warn: Optional[Callable[[str], Any]] = ...,
) -> Tuple[str, List[str], str, List[Dict[str, Any]], List[Dict[str, Any]]]: ...
def cli_main(argv: List[str]) -> int: ...
def read_run(path: Union[str, "os.PathLike[str]"]) -> Dict[str, Any]: ...
def info_keys(agents: bool) -> List[str]: ...
def assignment(m: int, k: int) -> List[int]: ...

@final
class Episodes:
    """A batch of episodes stepped together (the engine of shepherd.gym; not for direct use)."""

    def __new__(cls, n: int, control_period: float, obs: str, threads: Optional[int] = ...,
                agents: bool = ..., sensing_radius: Optional[float] = ...) -> "Episodes": ...
    @property
    def threads(self) -> int: ...
    def start(self, index: List[int], experiment: Experiment, seeds: List[Optional[int]],
              positions: Optional[List[Optional[Any]]] = ..., record: List[str] = ...,
              out: Optional[str] = ...) -> Dict[str, Any]: ...
    def start_one(self, experiment: Experiment, seed: Optional[int], positions: Optional[Any] = ...,
                  record: List[str] = ..., out: Optional[str] = ...) -> Tuple[Any, Dict[str, Any]]: ...
    def step(self, actions: Any, active: Optional[Any] = ..., v_max: Optional[float] = ...) -> Dict[str, Any]: ...
    def step_one(self, actions: Any, v_max: Optional[float] = ...) -> Tuple[Any, Dict[str, Any], bool, bool, Any]: ...
    def law(self, name: str, params: Optional[Dict[str, float]] = ..., float32: bool = ...) -> Any: ...
    def end(self, index: List[int]) -> List[Optional[Tuple[Dict[str, Any], List[str]]]]: ...
    def field(self) -> Any: ...
    def positions(self, i: int) -> Tuple[Any, Any, List[int], Any, float]: ...

def render_frame(sheep: Any, targets: List[int], shepherds: Any, target_trails: Any,
                 shepherd_trails: Any, goals: Any, stop_radius: float,
                 bounds: Tuple[Tuple[float, float], Tuple[float, float]], title: str,
                 width: int = ..., height: int = ...) -> Any: ...
