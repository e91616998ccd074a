"""The pamjoint rig line protocol, version 1 (docs/rig.md), shared by the device firmware
and the host. Plain ASCII lines ``$KIND,field,...*CS\\n``: CS is the XOR of every byte
between ``$`` and ``*`` as two upper-case hex digits. Integers only (microseconds,
microradians, micro-rad/s, pascals), so that a microcontroller never formats a float.

Written for MicroPython and CPython alike: no imports, no f-strings.
"""

VERSION = 1
MAX_LINE = 96  # bytes: a longer line is malformed

# device -> host
HELLO = "HELLO"  # HELLO,version,name
PEAK = "PK"  # PK,seq,t_us,peak_urad,width_us (the pulse fired at this peak)
SAMPLE = "SM"  # SM,t_us,theta_urad,omega_urad_s,p_pa
STATUS = "ST"  # ST,state,peaks,rejected,faults
ERROR = "ER"  # ER,code,detail
# host -> device
CONFIG = "CFG"  # CFG,key,value
START = "START"
STOP = "STOP"
ASK = "STATUS"
HEARTBEAT = "HB"  # HB,seq
WIDTH = "W"  # W,seq,width_us: the width of the pulse at peak seq + 1

FIELDS = {  # kind: number of integer fields (None: text fields)
    HELLO: None,
    PEAK: 4,
    SAMPLE: 4,
    STATUS: None,
    ERROR: None,
    CONFIG: None,
    START: 0,
    STOP: 0,
    ASK: 0,
    HEARTBEAT: 1,
    WIDTH: 2,
}


def checksum(body):
    c = 0
    for ch in body:
        c ^= ord(ch)
    return c


def encode(kind, *fields):
    """The line (with its newline) for a message."""
    body = kind
    for f in fields:
        body += "," + str(f)
    return "$" + body + "*" + ("%02X" % checksum(body)) + "\n"


class Malformed(Exception):
    """A line that is not a valid message: never acted on."""


def decode(line):
    """(kind, fields) of a line; fields are ints where the kind says so. Raises Malformed."""
    line = line.strip()
    if len(line) > MAX_LINE or len(line) < 4 or line[0] != "$":
        raise Malformed("framing")
    star = line.rfind("*")
    if star < 0 or len(line) - star != 3:
        raise Malformed("framing")
    body = line[1:star]
    try:
        cs = int(line[star + 1 :], 16)
    except ValueError:
        raise Malformed("checksum")
    if cs != checksum(body):
        raise Malformed("checksum")
    parts = body.split(",")
    kind = parts[0]
    if kind not in FIELDS:
        raise Malformed("kind")
    n = FIELDS[kind]
    if n is None:
        return kind, parts[1:]
    if len(parts) - 1 != n:
        raise Malformed("fields")
    try:
        return kind, [int(p) for p in parts[1:]]
    except ValueError:
        raise Malformed("fields")
