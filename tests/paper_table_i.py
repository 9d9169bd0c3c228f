"""Table I of the paper (Frontal Grasp Box), written out once for the tests that compare
against it. Order: Pre-Grasp, Grasp, Fingers Open, Fingers Close, Lift; row i receives."""

W0 = 3.6
TABLE_I_W_I = [
    [W0, -4, 0, -4, 0],
    [0, W0, 0, 0, -4],
    [0, 0, W0, -4, 0],
    [-4, 0, 0, W0, 0],
    [-4, 0, 0, 0, W0],
]
TABLE_I_W_G = [
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [-0.8, 0.0, -0.8, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0, 0.0],
    [0.0, -1.5, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, -1.5, 0.0],
]
