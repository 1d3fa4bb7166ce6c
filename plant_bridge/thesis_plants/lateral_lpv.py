"""The lateral linear models of Appendix A (CAS 24..36 m/s, 2000 m) as one parameter-varying
plant whose matrices follow the airspeed, the airspeed an undamped phugoid (7.4.2), with the
matched nonlinearity of Eq 7.26 (chapter 7).

    x_p' = A_p(V(t)) x_p + B_p(V(t)) [u + delta(x_p)]                              (Eq 7.25)

States x_p = [beta, r, phi, p] (rad, rad/s), inputs u = [delta_r, delta_a] (rad), the orders
of Eq 7.24. A_p(V), B_p(V) are interpolated linearly in CAS between the tabulated models and
held at the ends of the table.

Defects of the text and what was decided:

- 7.4.1 says 15 models from 24 to 38 m/s; Appendix A lists 13 (24..36). Only the 13 printed
  ones exist, so the plant is defined over CAS 24..36 and the phugoid stays inside it.
- Airspeed (Fig 7.2 is missing): V(t) = 30 + 5 sin(2 pi t / 30) m/s, an undamped phugoid of
  30 s period around the CAS-30 design point with amplitude 5 m/s (25..35 m/s: five tabulated
  models either side of the design point, one model of margin at each end of the table).
- Eq 7.26 lists |phi| r twice (rows 3 and 7). The plant keeps the printed sum
  (0.23 + 0.036) |phi| r, (0.018 + 0.14) |phi| r; a controller basis should hold the term once.
- Corrections of the table, from checking every entry against its neighbours in airspeed
  (``smoothness_defects`` is the check; tests/examples/test_lateral_lpv.py runs it):

  * CAS 35, A[0,3] and A[2,1] printed -0.001, a copy of CAS 34's value, corrected to -0.007.
    These two entries are the same quantity, sin(alpha_0) in beta' and tan(theta_0) in
    phi' (equal in level flight, theta_0 = alpha_0), and follow the trim angle of attack
    alpha_0(V) = a / V^2 - b: fitted to the other tabulated values from 25 to 36 m/s (a = 128,
    b = 0.112, every one within 0.003) it gives -0.0075 at 35 m/s, and the midpoint of CAS 34
    (-0.001) and CAS 36 (-0.013) is -0.007. The printed -0.001 makes a zero step between steps
    of -0.006..-0.012.
  * CAS 28, A[2,1] printed 0.05 while A[0,3] (the same quantity) is 0.052: set to 0.052
    (a rounding, not a garble; kept consistent).

  Checked and left as printed: A[0,2] = g / V_true (0.370 at 24 m/s .. 0.247 at 36 with
  V_true = CAS / sqrt(0.8217) at 2000 m: every printed value within 0.0065); L_p (A[3,3]) steps
  by -0.9 per m/s below 28 m/s and -0.27 above it, and A[0,3] of CAS 24 (0.12) lies 0.01 above
  the alpha_0 fit: both are the low-speed curvature that several entries share (L_beta, N_r,
  L_r), not isolated outliers. The column reading of the extraction (the 3rd and 4th columns
  of A run together in a few models) was checked model by model against these trends.

- The nominal model of 7.4.1 (A_p0, B_p0) is printed rounded and differs from Appendix A's CAS
  30 model by up to 0.07 (B: 10.2 vs 10.16, -3.94 vs -3.93, 24.83 vs 24.77). The printed T and
  A_0 of 7.4.1 are those of the 7.4.1 matrices (``ccf_transform`` reproduces T to 2e-4 and A_0 to
  0.01 from them, not from the table's), so ``NOMINAL_A_P0``/``NOMINAL_B_P0`` are 7.4.1's and the
  plant is the table: the design model is off the plant by that rounding even at CAS 30.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .sim import SampledPlant

CAS_MPS = tuple(range(24, 37))
STATE_NAMES = ("beta", "r", "phi", "p")
INPUT_NAMES = ("delta_r", "delta_a")

# Appendix A as printed (rows of A_p: beta', r', phi', p'; B_p columns: delta_r, delta_a)
_PRINTED: dict[int, tuple[str, str]] = {
    24: ("-0.17 -1.0 0.37 0.12 | 3.0 -1.35 0.0 -2.35 | 0.0 0.12 0 1.0 | -0.05 6.4 0.0 -6.04",
         "-0.08 -0.003 | 6.42 0.79 | 0.0 0.0 | -2.48 13.34"),
    25: ("-0.18 -1.0 0.35 0.09 | 3.1 -1.25 0.0 -2.34 | 0.0 0.09 0.0 1.0 | -0.25 5.98 0.0 -6.96",
         "-0.08 -0.004 | 7.01 0.82 | 0.0 0.0 | -2.72 15.3"),
    26: ("-0.19 -1.0 0.34 0.08 | 3.17 -1.17 0.0 -2.32 | 0.0 0.08 0.0 1.0 | -0.51 5.56 0.0 -7.93",
         "-0.09 -0.004 | 7.58 0.82 | 0.0 0.0 | -2.95 17.2"),
    27: ("-0.20 -1.0 0.33 0.065 | 3.24 -1.08 0.0 -2.29 | 0.0 0.065 0.0 1.0 "
         "| -0.8 5.17 0.0 -8.78",
         "-0.09 -0.004 | 8.21 0.82 | 0.0 0.0 | -3.18 19.07"),
    28: ("-0.20 -1.0 0.32 0.052 | 3.32 -1.02 0.0 -2.26 | 0.0 0.05 0.0 1.0 "
         "| -1.14 4.79 0.0 -9.42",
         "-0.1 -0.004 | 8.85 0.80 | 0.0 0.0 | -3.44 20.97"),
    29: ("-0.21 -1.0 0.306 0.04 | 3.39 -0.94 0.0 -2.22 | 0.0 0.04 0.0 1.0 "
         "| -1.49 4.47 0.0 -9.69",
         "-0.1 -0.004 | 9.49 0.78 | 0.0 0.0 | -3.68 22.87"),
    30: ("-0.21 -1.0 0.29 0.03 | 3.47 -0.88 0.0 -2.18 | 0.0 0.03 0.0 1.0 | -1.87 4.21 0.0 -9.96",
         "-0.11 -0.004 | 10.16 0.74 | 0.0 0.0 | -3.93 24.77"),
    31: ("-0.22 -1.0 0.29 0.02 | 3.55 -0.83 0.0 -2.15 | 0.0 0.02 0.0 1.0 | -2.27 3.98 0.0 -10.2",
         "-0.11 -0.004 | 10.85 0.71 | 0.0 0.0 | -4.19 26.75"),
    32: ("-0.23 -1.0 0.28 0.013 | 3.63 -0.79 0.0 -2.12 | 0.0 0.013 0.0 1.0 "
         "| -2.67 3.78 0.0 -10.48",
         "-0.11 -0.004 | 11.58 0.67 | 0.0 0.0 | -4.47 28.77"),
    33: ("-0.23 -1.0 0.27 0.005 | 3.71 -0.76 0.0 -2.10 | 0.0 0.005 0.0 1.0 "
         "| -3.07 3.63 0.0 -10.75",
         "-0.12 -0.004 | 12.34 0.64 | 0.0 0.0 | -4.75 30.82"),
    34: ("-0.24 -1.0 0.26 -0.001 | 3.79 -0.73 0.0 -2.08 | 0.0 -0.001 0.0 1.0 "
         "| -3.49 3.48 0.0 -11.01",
         "-0.12 -0.004 | 13.11 0.60 | 0.0 0.0 | -5.04 32.91"),
    35: ("-0.24 -1.0 0.25 -0.001 | 3.87 -0.71 0.0 -2.07 | 0.0 -0.001 0.0 1.0 "
         "| -3.91 3.37 0.0 -11.27",
         "-0.12 -0.004 | 13.89 0.56 | 0.0 0.0 | -5.32 35.02"),
    36: ("-0.25 -1.0 0.25 -0.013 | 3.96 -0.69 0.0 -2.05 | 0.0 -0.013 0.0 1.0 "
         "| -4.35 3.27 0.0 -11.53",
         "-0.13 -0.004 | 14.67 0.52 | 0.0 0.0 | -5.62 37.18"),
}

# (CAS, matrix, row, col) -> (printed, corrected, why); see the module docstring
CORRECTIONS: dict[tuple[int, str, int, int], tuple[str, str, str]] = {
    (35, "A", 0, 3): ("-0.001", "-0.007", "copy of CAS 34; trim alpha_0(V) = 128/V^2 - 0.112 "
                      "gives -0.0075; -0.007 is the midpoint of CAS 34 and 36"),
    (35, "A", 2, 1): ("-0.001", "-0.007", "same quantity as A[0,3] (tan theta_0 = sin alpha_0 "
                      "in level flight), same correction"),
    (28, "A", 2, 1): ("0.05", "0.052", "rounding of A[0,3] = 0.052, the same quantity"),
}

# 7.4.1's nominal (CAS 30) model as printed: the one the printed T, A_0 and K_x come from
NOMINAL_CAS_MPS = 30.0
NOMINAL_A_P0 = np.array([[-0.2, -1.0, 0.3, 0.03],
                         [3.5, -0.89, 0.0, -2.2],
                         [0.0, 0.03, 0.0, 1.0],
                         [-1.9, 4.2, 0.0, -9.9]])
NOMINAL_B_P0 = np.array([[-0.11, -0.004],
                         [10.2, 0.74],
                         [0.0, 0.0],
                         [-3.94, 24.83]])
# 7.4.1's printed T (x = T x_p), for comparison with ccf_transform(NOMINAL_A_P0, NOMINAL_B_P0)
PRINTED_T = np.array([[-0.0964, -0.0010, -0.0021, 0.0],
                      [0.0156, 0.0973, -0.0289, -0.0029],
                      [-0.0141, -0.0002, 0.0399, 0.0],
                      [0.0023, 0.0154, -0.0042, 0.0398]])

# Eq 7.26: delta(x_p) = W_delta^T phi_delta(x_p), columns [delta_r, delta_a]
DELTA_W = np.array([[-0.31, -0.03],
                    [-0.09, 0.056],
                    [0.23, 0.018],
                    [0.17, -0.023],
                    [0.04, -0.19],
                    [-0.013, 0.11],
                    [0.036, 0.14],
                    [0.09, -0.23]])
DELTA_NAMES = ("|beta|r", "|r|r", "|phi|r", "sin beta", "|phi|p", "|p|p", "|phi|r", "sin phi")

PHUGOID_PERIOD_S = 30.0
PHUGOID_AMPLITUDE_MPS = 5.0


def _parse(text: str) -> tuple[np.ndarray, np.ndarray]:
    """Matrix from 'a b | c d' rows, and the print resolution (10^-decimals) of each entry."""
    rows = [r.split() for r in text.split("|")]
    values = np.array([[float(v) for v in row] for row in rows])
    res = np.array([[10.0 ** -(len(v.split(".")[1]) if "." in v else 0) for v in row]
                    for row in rows])
    return values, res


def _table(corrected: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(A (13,4,4), B (13,4,2), resolution of A, resolution of B), corrected or as printed."""
    As, Bs, rAs, rBs = [], [], [], []
    for cas in CAS_MPS:
        a_txt, b_txt = _PRINTED[cas]
        A, rA = _parse(a_txt)
        B, rB = _parse(b_txt)
        if corrected:
            for (c, name, i, j), (printed, value, _) in CORRECTIONS.items():
                if c != cas:
                    continue
                M, R = (A, rA) if name == "A" else (B, rB)
                if not np.isclose(M[i, j], float(printed)):
                    raise AssertionError(f"correction of CAS {c} {name}[{i},{j}] does not match "
                                         f"the printed table")
                M[i, j] = float(value)
                R[i, j] = 10.0 ** -len(value.split(".")[1])
        As.append(A)
        Bs.append(B)
        rAs.append(rA)
        rBs.append(rB)
    return np.array(As), np.array(Bs), np.array(rAs), np.array(rBs)


def appendix_a(corrected: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """The 13 models (A (13,4,4), B (13,4,2)) for CAS 24..36, with CORRECTIONS applied."""
    A, B, _, _ = _table(corrected)
    return A, B


def smoothness_defects(corrected: bool = True, factor: float = 0.3) -> list[str]:
    """Entries that do not vary smoothly with airspeed.

    For every interior model i and entry, the value is compared with the midpoint of its two
    neighbours: a defect if ``|v_i - (v_{i-1} + v_{i+1}) / 2| > factor |v_{i+1} - v_{i-1}| + q``,
    with q the largest error the printed rounding can cause (half a unit of the last printed
    digit of v_i plus a quarter of each neighbour's). ``factor`` = 0.3 tolerates the low-speed
    curvature of L_p (0.20 at CAS 28) and flags a step that is flat between two steps of the
    same sign (0.5): on the printed table it flags CAS 34 and 35 in A[0,3] and A[2,1] (the flat
    step between them), on the corrected table nothing. Returns one line per defect.
    """
    A, B, rA, rB = _table(corrected)
    out = []
    for name, M, R in (("A", A, rA), ("B", B, rB)):
        for i in range(1, len(CAS_MPS) - 1):
            mid = 0.5 * (M[i - 1] + M[i + 1])
            span = np.abs(M[i + 1] - M[i - 1])
            q = 0.5 * R[i] + 0.25 * (R[i - 1] + R[i + 1])
            dev = np.abs(M[i] - mid)
            for j, k in zip(*np.nonzero(dev > factor * span + q + 1e-12), strict=True):
                out.append(f"CAS {CAS_MPS[i]} {name}[{j},{k}] = {M[i, j, k]:g} (neighbours "
                           f"{M[i - 1, j, k]:g}, {M[i + 1, j, k]:g})")
    return out


def interpolate(cas: float, corrected: bool = True) -> tuple[np.ndarray, np.ndarray]:
    """A_p, B_p at calibrated airspeed ``cas`` (linear between models, held at the ends)."""
    cas = float(cas)
    if not np.isfinite(cas):
        raise ValueError(f"airspeed must be finite, got {cas}")
    A, B = appendix_a(corrected)
    return _interp(A, B, cas)


def _interp(A: np.ndarray, B: np.ndarray, cas: float) -> tuple[np.ndarray, np.ndarray]:
    c = min(max(cas, CAS_MPS[0]), CAS_MPS[-1])
    i = min(int(np.floor(c)) - CAS_MPS[0], len(CAS_MPS) - 2)
    w = c - CAS_MPS[i]
    return (1 - w) * A[i] + w * A[i + 1], (1 - w) * B[i] + w * B[i + 1]


def phi_delta(xp: np.ndarray) -> np.ndarray:
    """The regressor of Eq 7.26 as printed (|phi| r twice)."""
    beta, r, phi, p = xp
    return np.array([abs(beta) * r, abs(r) * r, abs(phi) * r, np.sin(beta), abs(phi) * p,
                     abs(p) * p, abs(phi) * r, np.sin(phi)])


@dataclass(frozen=True)
class LateralLPVPlant:
    """Eq 7.25 over the Appendix A models with the phugoid airspeed of 7.4.2."""

    A_table: np.ndarray
    B_table: np.ndarray
    amplitude_mps: float = PHUGOID_AMPLITUDE_MPS
    period_s: float = PHUGOID_PERIOD_S
    center_mps: float = NOMINAL_CAS_MPS
    with_delta: bool = True

    def __post_init__(self) -> None:
        if not (np.isfinite(self.amplitude_mps) and self.amplitude_mps >= 0):
            raise ValueError(f"phugoid amplitude must be finite and >= 0, got "
                             f"{self.amplitude_mps}")
        if not (np.isfinite(self.period_s) and self.period_s > 0):
            raise ValueError(f"phugoid period must be positive, got {self.period_s}")
        lo, hi = self.center_mps - self.amplitude_mps, self.center_mps + self.amplitude_mps
        if lo < CAS_MPS[0] or hi > CAS_MPS[-1]:
            raise ValueError(f"phugoid airspeed {lo:g}..{hi:g} m/s leaves Appendix A's "
                             f"{CAS_MPS[0]}..{CAS_MPS[-1]} m/s")

    n = 4
    m = 2

    def airspeed(self, t: float) -> float:
        """V(t) = center + amplitude sin(2 pi t / period) (undamped phugoid, Fig 7.2)."""
        return self.center_mps + self.amplitude_mps * np.sin(2.0 * np.pi * t / self.period_s)

    def matrices(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        return _interp(self.A_table, self.B_table, self.airspeed(t))

    def delta(self, xp: np.ndarray) -> np.ndarray:
        """The matched nonlinearity of Eq 7.26 (zero if ``with_delta`` is False)."""
        if not self.with_delta:
            return np.zeros(2)
        return DELTA_W.T @ phi_delta(np.asarray(xp, dtype=float))

    def dynamics(self, t: float, xp: np.ndarray, u: np.ndarray) -> np.ndarray:
        A, B = self.matrices(t)
        return A @ xp + B @ (np.asarray(u, dtype=float) + self.delta(xp))

    def plant(self, x0: np.ndarray | None = None, dt: float = 0.01,
              substeps: int = 2) -> SampledPlant:
        x0 = np.zeros(4) if x0 is None else np.asarray(x0, dtype=float)
        if x0.shape != (4,) or not np.all(np.isfinite(x0)):
            raise ValueError(f"lateral x0 must be 4 finite numbers, got {x0}")
        return SampledPlant(self.dynamics, x0, 2, dt=dt, substeps=substeps)


def lateral_lpv_plant(amplitude_mps: float = PHUGOID_AMPLITUDE_MPS,
                      period_s: float = PHUGOID_PERIOD_S, with_delta: bool = True,
                      corrected: bool = True) -> LateralLPVPlant:
    """The chapter 7 plant (module docstring for every choice)."""
    A, B = appendix_a(corrected)
    return LateralLPVPlant(A_table=A, B_table=B, amplitude_mps=amplitude_mps,
                           period_s=period_s, with_delta=with_delta)
