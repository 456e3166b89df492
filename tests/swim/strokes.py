"""Strokes shared by the self-propelled tests (Fourier coefficients (2K+1, 3)).

IMPULSE, SPEED and EFFICIENCY are the optima of ``ojax.optimize_gait()`` and
``ojax.optimize_swim_stroke`` (speed; efficiency at the A* gait's speed) at their defaults
for the default arm, K = 3, stored so that the tests need not optimize.
"""

import numpy as np

IMPULSE = np.array([
    [-0.04013172975, 0.003697030882, 0.1080331367],
    [1.076189592, -1.035482349, 0.4689659279],
    [-0.0418020879, 0.001902700675, -0.01078191495],
    [0.0351603508, 0.003178050799, -0.03397289911],
    [-0.6391958853, 0.8842745479, 0.7950092852],
    [0.0009170184745, -2.200087898e-05, 0.01518190065],
    [-0.07271583705, 0.06902857892, -0.000726294679],
])  # fmt: skip
SPEED = np.array([
    [-0.09058522678, -0.01636765805, 0.1263649942],
    [0.8236629293, -0.7987833102, 0.06676439876],
    [-0.08277273008, 0.0393441605, -0.02405535756],
    [-0.005229313266, 0.01635961524, -0.01060791507],
    [-1.016529989, 1.262836203, 1.057395471],
    [0.04929796018, -0.0357406075, 0.01806654535],
    [-0.06683985179, 0.05175477079, -0.04431281614],
])  # fmt: skip
EFFICIENCY = np.array([
    [0.2944125908, -0.2017812955, 0.02343141316],
    [0.9675757117, -0.5546166758, 0.4718288381],
    [-0.0005450850125, 0.03582711046, -0.01458945809],
    [0.04251218463, 0.01957653319, -0.0740645943],
    [-0.404208361, 0.9622328658, 1.139855468],
    [-0.03578082724, 0.08013190321, 0.01431169086],
    [-0.04902805389, 0.005267206873, 0.01269452153],
])  # fmt: skip


def smooth_pair(K: int, rng: np.random.Generator, noise: float, spread: float):
    """Two smooth K-harmonic strokes: a full first harmonic (sine and cosine rows, fixed
    amplitudes), plus ``noise`` N(0, 1) on every coefficient; the second stroke is the first
    plus ``spread`` N(0, 1) (draws from ``rng`` in that order)."""
    c1 = np.zeros((2 * K + 1, 3))
    c1[1] = [1.1, -1.0, 0.5]
    c1[K + 1] = [-0.6, 0.9, 0.8]
    if noise:
        c1 += noise * rng.normal(size=c1.shape)
    return c1, c1 + spread * rng.normal(size=c1.shape)
