"""
Input shapers: how each edge of a rate pulse is split into smaller steps.

Each shaper is the list of impulse amplitudes (fractions of the rate jump,
summing to 1) applied half a vibration period apart, for an undamped mode:

- ZV (zero vibration) and ZVD (zero vibration and derivative), Singer &
  Seering 1990: no residual at the design frequency; ZVD also has a zero
  slope there, so it tolerates frequency errors.
- EI (extra-insensitive), Singhose, Seering & Singer 1994: as long as ZVD
  but it accepts a small residual V at the design frequency, and in
  exchange keeps the residual below V over a much wider band.  For an
  undamped mode the amplitudes are ((1 + V)/4, (1 - V)/2, (1 + V)/4).
"""
from __future__ import annotations

EI_TOLERANCE = 0.05      # V: the residual EI accepts at the design frequency (fraction)


def extra_insensitive(tolerance: float = EI_TOLERANCE) -> tuple:
    """Amplitudes of the undamped EI shaper for the residual `tolerance` V (0 < V < 1)."""
    if not 0.0 < tolerance < 1.0:
        raise ValueError(f'the EI tolerance must be between 0 and 1, got {tolerance}')
    return ((1.0 + tolerance) / 4.0, (1.0 - tolerance) / 2.0, (1.0 + tolerance) / 4.0)


SHAPERS = {'zv': (0.5, 0.5), 'zvd': (0.25, 0.5, 0.25), 'ei': extra_insensitive()}
