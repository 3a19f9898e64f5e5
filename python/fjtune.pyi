"""fjtune: simulate, tune, identify and assess a flexible joint driven by a BLDC motor.

Each function reads the configuration as the fjtune command does (defaults, then the TOML file
`config`, then the `set` overrides {key: value}) and returns the numbers the command writes.
SI units throughout. Ctrl-C stops tune, identify and robustness within about a second: they raise
KeyboardInterrupt, whose `result` attribute holds what finished (status 'interrupted').

Type stubs for the compiled module (python/module.cpp); Python.ModuleMatchesTheCli checks that they
name every function, parameter and default of the module.
"""
import os
from typing import Any, Dict, List, Optional, Sequence, Union

import numpy as np
import numpy.typing as npt

__version__: str
git_describe: str

Path = Union[str, os.PathLike]
Names = Union[str, Sequence[str]]
# A value of a configuration key: a number, a boolean, a TOML string (pi, "pi", [1, 2]), a list or
# a NumPy scalar or array (a per-joint value of an arm).
Value = Union[bool, int, float, str, Sequence[Any], np.generic, npt.NDArray[Any]]

class InputError(ValueError):
    """Bad input (a key, a value, a file): the message names it and the rule, as the CLI's exit 2."""

class Simulation:
    """The result of simulate()."""
    controller: str
    status: str
    """ok, diverged or failed"""
    message: str
    """why it diverged or failed; empty when ok"""
    t_stop: float
    """time of the last sample simulated, s"""
    samples: int
    metrics: Dict[str, Optional[float]]
    """metric name -> value, as metrics.json"""
    trajectory: Dict[str, npt.NDArray[np.float64]]
    """column -> array: trajectory.csv's columns, then the measured q_m, theta_m, Omega_m, I_m
    (an arm's with the joint's suffix, q_1, q_2; the three-phase drive: and ia, ib, ic, Te, sector)"""
    margins: Dict[str, Any]
    """the loop linearised at the hold: metrics.json's "margins" (stable, phase_margin_deg, gain_margin, Ms, ...)"""
    joints: Optional[List[Dict[str, Optional[float]]]]
    """an arm's metrics joint by joint (metrics.json's "joints"), else None"""
    drive: Optional[Dict[str, Any]]
    """the three-phase drive's metrics (plant.bldc.enabled) as metrics.json's "drive", else None"""

def simulate(config: Optional[Path] = None, controller: Optional[str] = None, set: Optional[Dict[str, Value]] = None,
             gains: Optional[Path] = None, log_every: int = 1, experiment: bool = False) -> Simulation:
    """One closed-loop run (fjtune simulate), kept in memory.

    config: a TOML file; controller: pi, smc, ismc, sta, ... (default: the config's); set: {key:
    value} overrides applied after the file; gains: a gains.json written by tune; log_every: keep
    every K-th sample in the trajectory; experiment: add the identification experiment's PRBS dither.
    """

def analyze(config: Optional[Path] = None, controller: Optional[str] = None, set: Optional[Dict[str, Value]] = None,
            gains: Optional[Path] = None, at: Optional[float] = None) -> Dict[str, Any]:
    """The loop linearised at the hold (fjtune analyze): margins.json's numbers and the linear model.

    Returns stable, phase_margin_deg, crossover_hz, gain_margin, Ms, ... and the state spaces
    {A, B, C, D, dt}: 'loop' L(z) = -C(z) P(z) broken at the torque command (control.ss(**r['loop'])
    and control.margin of python-control give the same margins), 'plant' P(z), 'compensator' C(z).
    at: the hold's link angle in rad (default: the trajectory's end). ValueError for a law without
    a linearisation (sta).
    """

def tune(config: Optional[Path] = None, controller: Optional[str] = None, set: Optional[Dict[str, Value]] = None,
         robust: bool = False, seed: Optional[int] = None, threads: int = 0, cost: Optional[str] = None) -> Dict[str, Any]:
    """Tune the gains by optimisation (fjtune tune); gains.json's object but its provenance.

    gains, cost, terms, metrics, constraints, margins, loop_constraints, status, initial, nominal
    (robust: uncertainty), merit, and on the three-phase drive three_phase (three_phase.json).
    robust: every candidate on the [uncertainty] set; seed: tuning.seed; threads: 0 for all cores;
    cost: 'motor' or 'link' (tune --cost), applied before set.
    """

def identify(log: Path, config: Optional[Path] = None, set: Optional[Dict[str, Value]] = None,
             free: Optional[Names] = None, fix: Optional[Names] = None, segment: int = 500, loss: str = "none",
             loss_scale: float = 3.0, max_iterations: int = 200) -> Dict[str, Any]:
    """Identify plant parameters from an experiment log (fjtune identify); identified.json's object
    but its provenance: parameters with standard errors, correlation, residuals, the adequacy
    verdict and advice.

    free / fix: the parameters to estimate, "R,L,KE" or a list; segment: samples per shooting
    segment; loss: none, huber or cauchy, with loss_scale.
    """

def robustness(config: Optional[Path] = None, set: Optional[Dict[str, Value]] = None, controllers: Names = "pi,smc",
               gains: Sequence[Path] = [], samples: Optional[int] = None, seed: Optional[int] = None,
               threads: int = 0) -> Dict[str, Any]:
    """Sweeps, Monte Carlo, worst case and margins (fjtune robustness); summary.json's object but its
    provenance and replay commands.

    Per candidate: nominal, monte_carlo (cost and metric summaries, spec_probability,
    stable_probability, Ms, win rates), worst_case, margins, sweeps; then box and spec.
    controllers: "pi,smc" or a list; gains: gains.json files replacing those controllers' gains;
    samples: Monte Carlo draws; seed: uncertainty.seed; threads: 0 for all cores.
    """
