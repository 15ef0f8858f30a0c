"""Zero-phase low-pass Q-filter for ILC (SPEC §1, Section IV, eq. 9: "Q[.] is a zero-phase low-pass filter").

Forward–backward Butterworth filtering: with H(z) the order-n digital Butterworth low-pass of cutoff f_c at
sample rate f_s (``scipy.signal.butter``, second-order sections), the signal is filtered forwards, then the
result backwards (``scipy.signal.sosfiltfilt``). The net frequency response is

    Q(e^{jw}) = H(e^{jw}) H(e^{-jw}) = |H(e^{jw})|^2        (real, non-negative: zero phase, no lag)

so the effective order is 2n and the magnitude at f_c is 1/2 (-6 dB), not 1/sqrt(2).

Edges. The record is finite, so both passes start from a transient. The signal is extended at each end by
``padlen`` samples before filtering (``padtype``: "odd" = point reflection about the end sample, which
continues a linear trend; "even" = mirror; "constant" = repeat the end sample; None = no extension), and scipy
starts each pass from the filter's steady state for the first extended sample, so a constant signal comes
through exactly.

``padlen=None`` (default) picks the extension from the filter itself: long enough for the slowest pole's
transient to decay to ``settle_tol`` (n = ceil(ln(settle_tol) / ln(max|pole|))). With that length the
forward–backward result no longer depends on which pass went first, so the filter is symmetric under time
reversal (Q[x reversed] = Q[x] reversed) up to about ``settle_tol`` plus the padding's own edge effect.
scipy's default (3 x the number of filter coefficients, 12 samples for order 4) is far shorter than the
transient of a low cutoff: the edges then depend on the pass order by tens of percent of the signal (0.37 for
unit-variance noise through order 2 at 20 Hz / 1 kHz). A signal shorter than that automatic
extension gets padlen = N - 1 (the most scipy allows); a logged debug message says so. An explicit ``padlen``
that does not fit (padlen >= N) is refused with an error instead.

Lifted form: the filter is linear in the signal (the extensions and initial states are linear in it), so on a
record of N samples it is an N x N matrix Q, obtained by filtering the N unit impulses; for m channels
filtered independently, the time-first lifted matrix is kron(Q, I_m). ``ilcframe.learning.convergence`` uses
it.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

import numpy as np
from scipy import signal

from ilcframe.learning._validate import LearningInputError, as_signal, restore

logger = logging.getLogger(__name__)

PADTYPES = ("odd", "even", "constant", None)


@dataclass(frozen=True)
class ZeroPhaseLowPass:
    """Forward–backward Butterworth low-pass. Call it on (N,) or (N, m) signals (filtered along time, axis 0).

    order: Butterworth order n >= 1 (the zero-phase filter has order 2n); cutoff_hz: 0 < f_c < f_s / 2;
    fs_hz: sample rate; padtype / padlen / settle_tol: edge handling (module docstring).
    """

    order: int
    cutoff_hz: float
    fs_hz: float
    padtype: str | None = "odd"
    padlen: int | None = None
    settle_tol: float = 1e-8
    sos: np.ndarray = field(init=False, repr=False, compare=False)
    settle_samples: int = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if isinstance(self.order, bool) or not isinstance(self.order, int | np.integer) or self.order < 1:
            raise LearningInputError(f"Q-filter order must be an integer >= 1, got {self.order!r}")
        if not (math.isfinite(self.fs_hz) and self.fs_hz > 0):
            raise LearningInputError(
                f"Q-filter fs_hz must be a positive sample rate in Hz, got {self.fs_hz!r}"
            )
        nyquist = 0.5 * self.fs_hz
        if not (math.isfinite(self.cutoff_hz) and self.cutoff_hz > 0):
            raise LearningInputError(f"Q-filter cutoff_hz must be > 0 Hz, got {self.cutoff_hz!r}")
        if self.cutoff_hz >= nyquist:
            raise LearningInputError(
                f"Q-filter cutoff_hz = {self.cutoff_hz} Hz is at or above the Nyquist frequency "
                f"{nyquist} Hz (fs_hz / 2 with fs_hz = {self.fs_hz}); choose a cutoff below {nyquist} Hz"
            )
        if self.padtype not in PADTYPES:
            raise LearningInputError(f"Q-filter padtype {self.padtype!r} is unknown; allowed: {PADTYPES}")
        if self.padlen is not None and (
            isinstance(self.padlen, bool) or not isinstance(self.padlen, int | np.integer) or self.padlen < 0
        ):
            raise LearningInputError(f"Q-filter padlen must be None or an integer >= 0, got {self.padlen!r}")
        if not (0 < self.settle_tol < 1):
            raise LearningInputError(f"Q-filter settle_tol must lie in (0, 1), got {self.settle_tol!r}")
        sos = signal.butter(int(self.order), self.cutoff_hz, btype="lowpass", fs=self.fs_hz, output="sos")
        _, poles, _ = signal.sos2zpk(sos)
        r_max = float(np.abs(poles).max())
        settle = math.ceil(math.log(self.settle_tol) / math.log(r_max)) if r_max > 0 else 1
        object.__setattr__(self, "sos", sos)
        object.__setattr__(self, "settle_samples", int(settle))

    def padlen_for(self, n_samples: int) -> int:
        """The extension length used on a record of ``n_samples`` samples (0 when padtype is None)."""
        if self.padtype is None:
            return 0
        if self.padlen is not None:
            if self.padlen >= n_samples:
                raise LearningInputError(
                    f"Q-filter padlen = {self.padlen} needs a signal longer than {self.padlen} samples, got "
                    f"N = {n_samples}; use a smaller padlen or padlen=None (automatic, clipped to N - 1)"
                )
            return int(self.padlen)
        if self.settle_samples > n_samples - 1:
            logger.debug(
                "Q-filter: %d-sample record is shorter than the %d-sample settling extension; padlen = %d",
                n_samples,
                self.settle_samples,
                n_samples - 1,
            )
        return min(self.settle_samples, n_samples - 1)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Q[x]: (N,) or (N, m) -> same shape, each channel filtered forwards and backwards in time."""
        arr, was_1d = as_signal(x, "Q-filter input")
        n = arr.shape[0]
        y = signal.sosfiltfilt(self.sos, arr, axis=0, padtype=self.padtype, padlen=self.padlen_for(n))
        return restore(y, was_1d)

    def magnitude(self, freqs_hz: np.ndarray) -> np.ndarray:
        """The zero-phase response |H(f)|^2 (real, in [0, 1]) at ``freqs_hz`` (any shape, returned alike)."""
        f = np.asarray(freqs_hz, dtype=float)
        _, h = signal.sosfreqz(self.sos, worN=f.ravel(), fs=self.fs_hz)
        return (np.abs(h) ** 2).reshape(f.shape)

    def lifted(self, n_samples: int, n_channels: int = 1) -> np.ndarray:
        """Lifted (N m, N m) matrix: Q @ vec(x) = vec(self(x)), x (N, m) stacked time-first (row-major)."""
        if n_samples < 1 or n_channels < 1:
            raise LearningInputError(
                f"lifted Q needs n_samples >= 1 and n_channels >= 1, got {n_samples}, {n_channels}"
            )
        q = self(np.eye(n_samples))  # column j = response to the unit impulse at sample j
        return np.kron(q, np.eye(n_channels))
