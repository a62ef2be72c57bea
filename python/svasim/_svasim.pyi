"""Type stubs of the extension module svasim._svasim (python/src/lib.rs)."""

from typing import Any, Dict, List, Optional, Sequence, Tuple

__version__: str

class SvasimError(ValueError):
    """Bad input, an I/O error or a failed run: the command line's one-line message."""

class SvasimDiverged(SvasimError):
    """A simulation diverged; nothing was written."""

class Scenario:
    """A validated scenario: its file (or ``<dict>``) and its tables. Immutable."""

    @staticmethod
    def load(path: str) -> Scenario: ...
    @staticmethod
    def from_dict(table: Dict[str, Any], name: Optional[str] = None) -> Scenario: ...
    def set(self, key: str, value: Any) -> Scenario:
        """A copy with the dotted ``key`` set to ``value``, validated."""
    def to_dict(self) -> Dict[str, Any]: ...
    @property
    def name(self) -> str: ...
    @property
    def path(self) -> str: ...

def run(
    scenario: Scenario, out: Optional[str] = None, rrd: bool = False
) -> Tuple[Tuple[List[str], List[bytes]], str, List[str]]: ...
def compare(
    scenario: Scenario, actuators: Sequence[str] = ...
) -> Tuple[str, str, List[Tuple[str, Tuple[List[str], List[bytes]]]]]: ...
def impedance(
    scenario: Scenario,
    joint: str,
    mode: str = "frequency",
    fmin: float = 0.1,
    fmax: float = 50.0,
    points: int = 15,
    amplitude_rad_s: float = 1.0,
    actuators: Sequence[str] = ...,
    under_command: bool = False,
) -> str: ...
def population_plan(scenario: Scenario) -> Tuple[int, int, List[str], List[str]]: ...
def population_validate(
    scenario: Scenario, runs: List[int], workers: Optional[int] = None
) -> None: ...
def population_rows(
    scenario: Scenario, runs: List[int], workers: Optional[int] = None
) -> Tuple[List[str], List[List[str]]]: ...
def population_write(
    scenario: Scenario,
    header: List[str],
    rows: List[List[str]],
    out: str,
    keep_diverged: bool = False,
) -> Tuple[str, str, str, str]: ...
def sva_thesis_parameters() -> List[Tuple[str, float]]: ...
def sva_steady_state(vin_v: float, params: Dict[str, float]) -> Tuple[float, float, float]: ...
def sva_transfer(
    which: str, re: List[float], im: List[float], params: Dict[str, float]
) -> Tuple[List[float], List[float]]: ...
def sva_impedance_dc(params: Dict[str, float]) -> float: ...
def sva_efficiency(b1_nms_per_rad: float, b2_nms_per_rad: float) -> float: ...
