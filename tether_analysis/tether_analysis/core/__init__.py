"""Numerical core of the tether analysis: no ROS imports.

stability - linearization and eigenanalysis of the equilibrium (eqs. 23-24, Table 3), the verdict
modes     - pendular / longitudinal / transverse identification, end-point components (Table 4)
sweep     - what one sweep point computes (stability, converged N, Monte Carlo run); the map of Figs. 4-6
spectrum  - streaming spectra of unevenly arriving samples (Fig. 7, used live)
"""

from .modes import ModeKind, classify_mode, tip_components
from .spectrum import NotReadyError, Peak, Spectrum, StreamingSpectrum
from .stability import VERDICTS, Mode, StabilityResult, Verdict, analyse, analyse_auto, decide, stability_summary
from .sweep import StabilityMap

__all__ = [
    "VERDICTS",
    "Mode",
    "ModeKind",
    "NotReadyError",
    "Peak",
    "Spectrum",
    "StabilityMap",
    "StabilityResult",
    "StreamingSpectrum",
    "Verdict",
    "analyse",
    "analyse_auto",
    "classify_mode",
    "decide",
    "stability_summary",
    "tip_components",
]
