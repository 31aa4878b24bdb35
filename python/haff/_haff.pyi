"""Type stubs of the compiled extension ``haff._haff`` (python/src/lib.rs). Use the
functions of the ``haff`` package; these are its building blocks."""

from typing import Optional

import numpy as np
import numpy.typing as npt

VERSION: str

def evaluate(
    quantity: str,
    xi: npt.NDArray[np.float64],
    beta: npt.NDArray[np.float64],
    t_s: npt.NDArray[np.float64],
    t_r: npt.NDArray[np.float64],
    theta: npt.NDArray[np.float64],
    method: str,
    tol: Optional[float],
    samples: Optional[int],
    seed: int,
    sampler: str,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """``quantity`` in {"gamma_tilde", "d_rr", "d_rs", "gamma_o"} (all in d^2) at every
    point of the equally long 1-D arrays, in parallel without the GIL: (value, error,
    tolerance met). A bad point raises ValueError with the library's message and the
    point's flat index in its ``index`` attribute."""

def hcs_json(xi: float, beta: float, alpha: float, nodes: int) -> str:
    """The JSON text of ``haff hcs --json``."""

def evolve(
    xi: float,
    beta: float,
    alpha: float,
    t_s0: Optional[float],
    t_r0: Optional[float],
    theta0: Optional[float],
    until_temperature: float,
    until_time: Optional[float],
    density: float,
    tol: float,
    points_per_decade: int,
    nodes: int,
    max_steps: int,
) -> tuple[
    tuple[
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
        npt.NDArray[np.float64],
    ],
    float,
    tuple[int, int],
    Optional[str],
]:
    """``haff evolve``: (time, tau, T, T_S, T_R, theta), Gamma~_o [d^2], (accepted,
    rejected) steps, why it stopped early (None if it reached its target)."""

def cli_main(argv: list[str]) -> int:
    """Run the haff command line (argv[0] is the program name); its exit status."""

def dem_flags() -> list[str]:
    """The long flags of ``haff dem`` in this build."""
