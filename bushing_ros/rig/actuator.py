"""The servo-hydraulic actuator: a position loop seen as a second-order lag.

    X(s) / U(s) = wn^2 / (s^2 + 2 zeta wn s + wn^2)

The command u is piecewise linear between samples (that is what a program renders), so the
first-order-hold discretisation is exact on the sample grid: the actual position at each sample
is the continuous system's response, not an approximation of it.
"""

from dataclasses import dataclass

import numpy as np
from scipy.signal import cont2discrete, lfilter, lfiltic


@dataclass(frozen=True)
class SecondOrderActuator:
    """A displacement actuator as a second-order low pass: natural frequency (Hz) and damping
    ratio; `respond` gives the actual positions (m) for a commanded history on a grid of
    constant step."""
    natural_frequency_hz: float
    damping_ratio: float = 0.7

    @property
    def wn(self) -> float:
        return 2.0 * np.pi * self.natural_frequency_hz

    def discrete(self, period_s: float):
        """(b, a) of the exact FOH discretisation on a grid of step period_s."""
        wn, z = self.wn, self.damping_ratio
        num, den, _ = cont2discrete(([wn * wn], [1.0, 2.0 * z * wn, wn * wn]), period_s,
                                    method="foh")
        b = np.atleast_1d(np.squeeze(num)).astype(float)
        a = np.atleast_1d(np.squeeze(den)).astype(float)
        return b / a[0], a / a[0]

    def respond(self, command, period_s: float, past_command=None, past_actual=None):
        """Actual positions for `command`, from rest or continuing after the past samples."""
        b, a = self.discrete(period_s)
        command = np.asarray(command, dtype=float)
        order = max(len(a), len(b)) - 1
        if past_command is None or len(past_command) == 0:
            zi = np.zeros(order)
        else:
            y = np.asarray(past_actual, dtype=float)[::-1][:order]
            x = np.asarray(past_command, dtype=float)[::-1][:order]
            zi = lfiltic(b, a, np.pad(y, (0, order - len(y))), np.pad(x, (0, order - len(x))))
        out, _ = lfilter(b, a, command, zi=zi)
        return out
