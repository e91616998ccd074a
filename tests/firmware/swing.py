"""A swinging joint for the firmware's tests, on MicroPython and CPython alike:
theta = A cos(w t), the lines the device reads and its valve logged with their times,
every line it writes decoded (a line that does not decode is a defect)."""

import math

try:
    from pamjoint.rig.firmware import protocol as P
    from pamjoint.rig.firmware.device import Device
except ImportError:  # MicroPython, in the firmware's folder
    import protocol as P
    from device import Device

TICK = 1000  # us: the tests sample at 1 kHz


class SwingHAL:
    def __init__(self, amplitude=0.13, omega=7.1):
        self.t = 0
        self.a = amplitude
        self.w = omega
        self.inbox = []
        self.out = []
        self.events = []  # (t, what, detail)
        self.is_open = False

    def ticks_us(self):
        return self.t

    def read(self):
        s = self.t * 1e-6
        return self.a * math.cos(self.w * s), -self.a * self.w * math.sin(self.w * s), 1.5e5

    def valve(self, on):
        if on != self.is_open:
            self.events.append((self.t, "valve", on))
        self.is_open = on

    def read_line(self):
        if not self.inbox:
            return None
        line = self.inbox.pop(0)
        self.events.append((self.t, "line", line))
        return line

    def write(self, text):
        self.out.append((self.t, P.decode(text)))  # every line the device writes decodes

    def pulses(self):
        """(open, close) times of every finished valve pulse."""
        out = []
        for t, what, on in self.events:
            if what == "valve":
                if on:
                    out.append([t, None])
                elif out and out[-1][1] is None:
                    out[-1][1] = t
        return [(a, b) for a, b in out if b is not None]


def line(body):
    return "$" + body + "*" + ("%04X" % P.crc16(body)) + "\n"


def run(dev, hal, t_end, answer=None, heartbeat=True):
    """Tick at 1 kHz to t_end; a heartbeat every 100 ms, each peak answered with
    ``answer`` us (None: not answered)."""
    seen = len(hal.out)
    while hal.t < t_end:
        hal.t += TICK
        if heartbeat and hal.t % 100000 == 0:
            hal.inbox.append(P.encode(P.HEARTBEAT, hal.t))
        dev.tick(hal.t)
        for _, msg in hal.out[seen:]:
            if msg[0] == P.PEAK and answer is not None:
                hal.inbox.append(P.encode(P.WIDTH, msg[1][0], answer))
        seen = len(hal.out)


def running():
    """A device started at t = 0 on the swing, after 2 s of it (a period measured)."""
    hal = SwingHAL()
    dev = Device(hal)
    dev.receive(P.encode(P.START), 0)
    run(dev, hal, 2000000)
    return hal, dev


def until_open(dev, hal):
    """Tick until the valve opens; the time it opened."""
    while not hal.is_open:
        hal.t += TICK
        dev.tick(hal.t)
    return hal.t


def widths_after(hal, t):
    return [b - a for a, b in hal.pulses() if a >= t]
