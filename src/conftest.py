"""For ``python -m pytest --doctest-modules src/pamjoint``: the board-only firmware
modules (they import MicroPython's ``machine``) are not collected; plots draw off-screen."""

import matplotlib

matplotlib.use("Agg")

collect_ignore = [  # MicroPython only: the board's HAL and entry, the unix port's HAL
    "pamjoint/rig/firmware/hal_board.py",
    "pamjoint/rig/firmware/main.py",
    "pamjoint/rig/firmware/hal_unix.py",
]
