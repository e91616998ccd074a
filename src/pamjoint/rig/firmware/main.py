"""The pamjoint rig firmware's entry point on the board (MicroPython runs main.py at boot).

Whatever ends the device's loop, the valve's pin is driven low; Ctrl-C (from the REPL)
then stops at the prompt, any other exception restarts the board into its safe state
(valve closed, idle until the host's START) after two seconds, time enough to interrupt.
"""

import time

import machine
from device import Device
from hal_board import VALVE_PIN, BoardHAL

try:
    Device(BoardHAL()).run()
except KeyboardInterrupt:
    machine.Pin(VALVE_PIN, machine.Pin.OUT, value=0)
    raise
except Exception as exc:  # noqa: BLE001 - any failure: close, say it, restart safe
    machine.Pin(VALVE_PIN, machine.Pin.OUT, value=0)
    print("pamjoint-rig: stopped by", repr(exc), "- restarting")
    time.sleep(2)
    machine.reset()
