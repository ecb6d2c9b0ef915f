"""The paper's reported values, quoted for comparison (never used as our results).

Source: "Results and discussions" of the paper (/work/shared/paper/cable-effect-paper.txt).
Losses are the paper's Eq. 3 (≈ MSE of F and 10·T after training).
"""

from __future__ import annotations

from typing import Any

#: Per experiment: caption, columns, rows and a note; quoted as printed in the paper.
PAPER: dict[str, dict[str, Any]] = {
    "table1": {
        "caption": "Paper, Table 1: model performance of different cable representations "
        "(same CNN; 51 nodes, 10 configured points)",
        "columns": ["Cable representation", "Train", "Test"],
        "rows": [
            ["OF for all features", 12.1249, 19.1262],
            ["RF for all features", 12.2217, 17.2607],
            ["RF for configured features", 13.3554, 17.7963],
            ["FM for configured features", 12.0523, 17.0985],
            ["EFM for configured features", 11.3252, 16.1384],
        ],
    },
    "table2": {
        "caption": "Paper, Table 2: RCEN under different measurement noise",
        "columns": ["Noise σ (mm)", "SNR (dB)", "Train", "Test"],
        "rows": [
            [0.0, "Inf", 3.3643, 6.4203],
            [0.1, 72.74, 3.5029, 6.9871],
            [0.2, 66.72, 4.2574, 7.4179],
            [0.333, 62.28, 4.4588, 8.2097],
            [0.5, 58.76, 5.6446, 9.1494],
            [1.0, 52.74, 5.9922, 10.9922],
            [2.0, 46.72, 8.1113, 13.1932],
            [5.0, 38.76, 12.5032, 16.9725],
            [10.0, 32.74, 15.1758, 20.2373],
        ],
    },
    "table3": {
        "caption": "Paper, Table 3: estimation performance of the methods (real robot data)",
        "columns": ["Modeling method", "Train", "Test"],
        "rows": [
            ["PLSR", 35.1249, 46.6628],
            ["MLP", 14.6217, 20.9916],
            ["CNN", 14.1071, 19.0665],
            ["bi-LSTM", 15.0160, 18.5227],
            ["RCEN", 13.3758, 16.4741],
        ],
    },
    "fig8": {
        "caption": "Paper, Fig. 8 and text: RCEN prediction error on one real manipulation",
        "columns": ["Quantity", "≤ 0.25 m/s", "up to 1.0 m/s"],
        "rows": [
            ["mean force error (N)", 0.503, 1.257],
            ["mean torque error (N·m)", 0.087, 0.246],
            ["max force error (N)", 1.272, 3.502],
            ["max torque error (N·m)", 0.284, 0.425],
            ["error ratio force (%)", 5.2, 12.6],
            ["error ratio torque (%)", 9.1, 14.7],
        ],
    },
    "fig9": {
        "caption": "Paper, Fig. 9 (text): error stable at low speed, rising quickly above "
        "about 0.1 m/s; sharp rise at T_s = 0.1 from camera blur",
        "columns": ["Claim"],
        "rows": [["error grows with manipulation speed"], ["accuracy > 85 % up to 1.0 m/s"]],
    },
    "timing": {
        "caption": "Paper: average computing time per estimate (RTX 3080 GPU machine)",
        "columns": ["Method", "Time"],
        "rows": [
            ["PLSR0 / PLSR1", "< 200 µs"],
            ["MLP", "≈ 1 ms"],
            ["CNN", "≈ 5 ms"],
            ["bi-LSTM", "≈ 18 ms"],
            ["RCEN", "≈ 34 ms"],
        ],
    },
    "control": {
        "caption": "Paper, Fig. 11: stable positioning error with the 1.5 kg cable",
        "columns": ["Controller", "Positioning error"],
        "rows": [
            ["no payload (PID or DRSMC)", "< 0.01 mm"],
            ["PID with cable", "0.3 mm"],
            ["DRSMC + cable model", "< 0.01 mm"],
        ],
    },
}

#: Scalar paper values set beside a measured metric of the same name, in the metric's own
#: unit (fractions for ratios, which the report prints as percentages).
PAPER_SCALARS: dict[tuple[str, str], float] = {
    ("fig8", "mean_force_error"): 0.503,
    ("fig8", "mean_torque_error"): 0.087,
    ("fig8", "max_force_error"): 1.272,
    ("fig8", "max_torque_error"): 0.284,
    ("fig8", "error_ratio_force"): 0.052,
    ("fig8", "error_ratio_torque"): 0.091,
    ("control", "pid_error_mm"): 0.3,
}
