"""Figures from the thesis (Q-Learning Accelerator Chip Design for Robot Path Planning, 2022) that the project reproduces or compares against."""

import numpy as np

#: Figure 3.9: the Q-table trained on FrozenLake 4x4, in Gymnasium column order
#: (Left, Down, Right, Up). Remap with :func:`qaccel.qtable.from_gymnasium`.
FIG_3_9_GYM = np.array([
    [0.54280691, 0.49507268, 0.49046761, 0.4879708],
    [0.34076411, 0.38259701, 0.34038782, 0.50364463],
    [0.41623005, 0.4275343, 0.39877404, 0.47476726],
    [0.33092483, 0.27176289, 0.30464656, 0.44931632],
    [0.55549163, 0.19025993, 0.23049143, 0.41713372],
    [0.0, 0.0, 0.0, 0.0],
    [0.25712276, 0.12218955, 0.15739433, 0.10350397],
    [0.0, 0.0, 0.0, 0.0],
    [0.36276422, 0.36806197, 0.46927636, 0.59200631],
    [0.41750877, 0.61508794, 0.46192973, 0.33323423],
    [0.54586577, 0.36901888, 0.33970338, 0.23047793],
    [0.0, 0.0, 0.0, 0.0],
    [0.0, 0.0, 0.0, 0.0],
    [0.54680973, 0.56743614, 0.74351255, 0.55522483],
    [0.70158606, 0.86730397, 0.73039726, 0.72871119],
    [0.0, 0.0, 0.0, 0.0],
])

#: Table 3.2 (Python, slippery): (last tile, steps, reward) per episode.
TABLE_3_2 = [("O", 19, 0), ("O", 28, 0), ("E", 16, 1), ("E", 25, 1), ("E", 32, 1)]
#: Table 3.3 (Verilog, greedy): five identical episodes.
TABLE_3_3 = [("O", 5, 0)] * 5
#: Table 3.4 hyperparameters.
ALPHA, GAMMA, EPSILON0, EPSILON_DECAY, EPSILON_MIN = 0.1, 0.99, 1.0, 0.995, 0.01
#: Table 3.5 and section 4.5.1.
CLOCK_MHZ = 62.5
CHIP_AREA_MM2 = 25.0
PYTHON_TIME_S = 6.08e-3
VERILOG_TIME_S = 30e-9
#: Table 4.3 block areas at 180 nm (hand layout), in µm².
TABLE_4_3_UM2 = {
    "Inverter": 2675, "Buffer": 7811, "2 Input OR Gate": 4387, "2 Input AND Gate": 4280,
    "3 Input AND Gate": 5243, "2 Input NAND Gate": 3531, "3 Input NAND Gate": 3424,
    "2 Input NOR Gate": 6955, "Half Adder": 10767, "Full Adder": 14659,
    "Full Subtractor": 14873, "2 to 4 Decoder": 19097, "4bit 4x1 Mux": 66331,
    "2bit Full Subtractor": 36643, "2bit Adder": 32400, "4bit Adder": 68363,
    "8bit Counter": 0.1407e6, "8bit Comparator": 0.3659e6, "1bit SRAM cell": 7469,
    "256bit SRAM": 3.248e6,
}
#: Table 3.6 power of the thesis chip (mW): core dynamic and static, the I/O (pad ring, 40 pins), total.
TABLE_3_6_MW = {"core_dynamic": 0.73, "core_static": 39.76, "io": 7.88, "total": 48.37}
