"""The pamjoint rig firmware's entry point on the board (MicroPython runs main.py at boot)."""

from device import Device
from hal_board import BoardHAL

Device(BoardHAL()).run()
