"""Type stubs for the Rust extension (checked with mypy.stubtest)."""

from typing import Any, final

import numpy as np
import numpy.typing as npt

__all__ = [
    "actuator_presets_json",
    "default_params_json",
    "validate_params_json",
    "default_config_json",
    "validate_config_json",
    "paper_gain_kg",
    "paper_controller_json",
    "passive_controller_json",
    "equivalent_delay_s",
    "actuator_response",
    "read_at2",
    "read_table",
    "default_synthetic_json",
    "synthetic",
    "simulate",
    "Record",
    "Episode",
    "Batch",
    "N_SIGNALS",
    "SIGNALS",
    "OBS_HIGH",
    "OBS_MEASURED",
    "MAX_PENDING",
    "OBS_FIELDS",
    "PAPER_Q22",
    "PAPER_Q22_DEFAULT",
    "G",
    "INCH",
    "LBF",
]

OBS_MEASURED: int
MAX_PENDING: int

OBS_FIELDS: list[str]
PAPER_Q22: list[float]
PAPER_Q22_DEFAULT: float
G: float
INCH: float
LBF: float

def default_params_json() -> str: ...
def actuator_presets_json() -> str: ...
def validate_params_json(params_json: str) -> str: ...
def default_config_json() -> str: ...
def validate_config_json(config_json: str) -> str: ...
def paper_gain_kg(q22: float, r: float, weight_n: float) -> float: ...
def paper_controller_json(q22: float, r: float, weight_n: float) -> str: ...
def passive_controller_json() -> str: ...
def equivalent_delay_s(params_json: str) -> float: ...
def actuator_response(params_json: str, freq_hz: float) -> tuple[float, float]: ...
def read_at2(path: str, max_pga_g: float = 5.0) -> tuple[npt.NDArray[np.float64], float, str]: ...
def read_table(path: str, dt: float | None = None, unit_m_s2: float = 9.80665, max_pga_g: float = 5.0) -> tuple[npt.NDArray[np.float64], float, str]: ...
def default_synthetic_json() -> str: ...
def synthetic(spec_json: str, seed: int) -> tuple[npt.NDArray[np.float64], float, str]: ...
def simulate(
    params_json: str,
    name: str,
    dt: float,
    accel: npt.NDArray[np.float64],
    controller_json: str,
    seed: int = 0,
    history: bool = False,
) -> tuple[str, dict[str, npt.NDArray[np.float64]] | None]: ...

@final
class Record:
    def __new__(cls, name: str, dt: float, accel: npt.NDArray[np.float64]) -> Record: ...
    def view(self, scale: float, start: int, stop: int, name: str) -> Record: ...
    @property
    def name(self) -> str: ...
    @property
    def dt(self) -> float: ...
    @property
    def pga(self) -> float: ...
    def __len__(self) -> int: ...
    def accel(self) -> npt.NDArray[np.float64]: ...

@final
class Episode:
    def __new__(
        cls,
        params_json: str,
        record: Record,
        controller_json: str,
        config_json: str,
        seed: int,
    ) -> Episode: ...
    def step(self, action: float) -> tuple[float, bool, bool, bool, bool]: ...
    def observe(self, out: npt.NDArray[np.float32]) -> None: ...
    @property
    def obs_size(self) -> int: ...
    @property
    def time(self) -> float: ...
    @property
    def step_index(self) -> int: ...
    @property
    def n_steps(self) -> int: ...
    @property
    def done(self) -> bool: ...
    def signals(self) -> dict[str, float]: ...
    def metrics_json(self) -> str: ...
    def history(self) -> dict[str, npt.NDArray[np.float64]] | None: ...

N_SIGNALS: int
SIGNALS: list[str]
OBS_HIGH: list[float]

@final
class Batch:
    def __new__(cls, n: int, obs_size: int) -> Batch: ...
    @property
    def num_rows(self) -> int: ...
    @property
    def max_steps(self) -> int | None: ...
    @max_steps.setter
    def max_steps(self, value: int | None) -> None: ...
    def set(
        self,
        i: int,
        params_json: str,
        record: Record,
        controller_json: str,
        config_json: str,
        seed: int,
    ) -> None: ...
    def observe(self, obs: npt.NDArray[np.float32]) -> None: ...
    def step(
        self,
        actions: npt.NDArray[np.float64],
        skip: npt.NDArray[np.bool_],
        obs: npt.NDArray[np.float32],
        rewards: npt.NDArray[np.float64],
        flags: npt.NDArray[np.bool_],
        signals: npt.NDArray[np.float64],
    ) -> None: ...
    def check_actions(self, actions: Any) -> npt.NDArray[np.float64]: ...
    def step_sb3(
        self, actions: Any
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.float32], npt.NDArray[np.bool_], list[tuple[int, bool]]]: ...
    def signals(self, out: npt.NDArray[np.float64]) -> None: ...
    def metrics_json(self, i: int) -> str: ...
    def history(self, i: int) -> dict[str, npt.NDArray[np.float64]] | None: ...
