"""Type stubs of the native module (shepherd._shepherd): conversions and library calls only."""

from typing import Any, Callable, Dict, List, Optional, Sequence, Tuple, Union

__version__: str

class ConfigError(ValueError):
    key: Optional[str]

class SimulationError(RuntimeError):
    time: float

class OutputError(OSError):
    path: Optional[str]
class StudyError(RuntimeError): ...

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
    def config_json(self) -> str: ...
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
    ) -> Tuple[str, Dict[str, Any], List[str], Optional[str]]: ...

PROGRESS_EVERY: float

def obs_rows(obs: str, n_sheep: int, n_shepherds: int, n_targets: int) -> int: ...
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
) -> Tuple[str, List[str], List[str]]: ...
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
) -> Tuple[str, List[str], str]: ...
def version() -> str: ...

class Episodes:
    """A batch of episodes stepped together (the engine of shepherd.gym; not for direct use)."""

    def __init__(self, n: int, control_period: float, obs: str, threads: Optional[int] = ...) -> None: ...
    @property
    def threads(self) -> int: ...
    def start(self, index: List[int], experiment: Experiment, seeds: List[Optional[int]],
              positions: Optional[List[Optional[Any]]] = ..., record: List[str] = ...,
              out: Optional[str] = ...) -> Dict[str, Any]: ...
    def step(self, actions: Any, active: Optional[List[bool]] = ...) -> Dict[str, Any]: ...
    def law(self, name: str, params: Optional[Dict[str, float]] = ...) -> Any: ...
    def end(self, index: List[int]) -> List[Optional[Tuple[str, List[str]]]]: ...
    def positions(self, i: int) -> Tuple[Any, Any, int, float]: ...

def render_frame(sheep: Any, target: int, shepherd: Tuple[float, float], target_trail: Any,
                 shepherd_trail: Any, stop_radius: float,
                 bounds: Tuple[Tuple[float, float], Tuple[float, float]], title: str,
                 width: int = ..., height: int = ...) -> Any: ...
