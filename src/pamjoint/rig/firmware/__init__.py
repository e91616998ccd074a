"""The pamjoint rig firmware (MicroPython): copy protocol.py, device.py, hal_board.py and
main.py to the board (``pamjoint rig firmware DIR`` writes them); hal_unix.py runs the same
device on MicroPython's unix port against the rig simulator (``--hal unix``)."""
