"""The pamjoint rig firmware (MicroPython): copy protocol.py, device.py, hal_board.py and
main.py to the board (``pamjoint rig firmware DIR`` writes them)."""
