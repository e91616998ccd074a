"""The pamjoint rig line protocol, version 3 (docs/rig.md), shared by the device firmware
and the host. Plain ASCII lines ``$KIND,field,...*CRC\\n``: CRC is the CRC-16/CCITT-FALSE
(polynomial 0x1021, start 0xFFFF) of every byte between ``$`` and ``*`` as four upper-case
hex digits. It catches every error of one, two or three bits and every burst of up to 16
bits (so every swap of two neighbouring characters), which version 1's XOR did not
(``$W,1,010000*67`` passed for ``$W,1,100000*67``). Integers only (microseconds,
microradians, micro-rad/s, pascals), so that a microcontroller never formats a float; a
line is printable ASCII only. Version 3 confirms each setting by name and value (``SET``)
and refuses one by name, range and value (``ER,refused,...``).

Written for MicroPython and CPython alike: no imports, no f-strings.
"""

VERSION = 3
MAX_LINE = 96  # bytes: a longer line is malformed
_HEX = "0123456789ABCDEF"
_DIGITS = "0123456789"

# device -> host
HELLO = "HELLO"  # HELLO,version,name
PEAK = "PK"  # PK,seq,t_us,peak_urad,width_us (the pulse fired at this peak)
SAMPLE = "SM"  # SM,t_us,theta_urad,omega_urad_s,p_pa
STATUS = "ST"  # ST,state,peaks,rejected,faults
SET = "SET"  # SET,key,value: a setting applied (the answer to CFG)
ERROR = "ER"  # ER,code,detail... (ER,refused,key,low..high,value: a setting refused)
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
    SET: None,
    ERROR: None,
    CONFIG: None,
    START: 0,
    STOP: 0,
    ASK: 0,
    HEARTBEAT: 1,
    WIDTH: 2,
}
HOST_KINDS = (CONFIG, START, STOP, ASK, HEARTBEAT, WIDTH)  # what only a host sends
DEVICE_KINDS = (HELLO, PEAK, SAMPLE, STATUS, SET, ERROR)


def integer(text):
    """The integer a field writes plainly (ASCII digits, an optional leading minus, no
    leading zero), else None: "+5", " 5", "05", "1_0" and non-ASCII digits are not."""
    digits = text[1:] if text[:1] == "-" else text
    if not digits or (len(digits) > 1 and digits[0] == "0"):
        return None
    for ch in digits:
        if ch not in _DIGITS:
            return None
    return int(text)


def clamp_us(seconds, low_us, high_us):
    """A width in seconds as the protocol's integer microseconds inside [low_us, high_us]
    (both inclusive): rounded to the nearest microsecond, then held to the limits. The
    one conversion of a width: the host's answer never lands outside the limits it set
    (a width saturated at T_F/2 rounds at most to the floored limit, never 1 us over),
    and the device fires a width only where low_us <= width <= high_us."""
    us = int(round(seconds * 1e6))
    return low_us if us < low_us else high_us if us > high_us else us


def crc16(body):
    """CRC-16/CCITT-FALSE of a text's bytes (its check value for "123456789" is 0x29B1)."""
    c = 0xFFFF
    for ch in body:
        c ^= (ord(ch) & 0xFF) << 8
        for _ in range(8):
            c = ((c << 1) ^ 0x1021) & 0xFFFF if c & 0x8000 else (c << 1) & 0xFFFF
    return c


def encode(kind, *fields):
    """The line (with its newline) for a message."""
    body = kind
    for f in fields:
        body += "," + str(f)
    return "$" + body + "*" + ("%04X" % crc16(body)) + "\n"


class Malformed(Exception):
    """A line that is not a valid message: never acted on."""


def _strip_newline(line):
    if line.endswith("\n"):
        line = line[:-1]
    if line.endswith("\r"):
        line = line[:-1]
    return line


def decode(line):
    """(kind, fields) of a line (its newline, or CR LF, may end it; nothing else is
    stripped); fields are ints where the kind says so. Raises Malformed."""
    line = _strip_newline(line)
    if len(line) > MAX_LINE or len(line) < 7 or line[0] != "$":
        raise Malformed("framing")
    for ch in line:
        if not " " <= ch <= "~":
            raise Malformed("characters")  # printable ASCII only
    star = len(line) - 5
    if line[star] != "*":
        raise Malformed("framing")
    body = line[1:star]
    crc = line[star + 1 :]
    for ch in crc:
        if ch not in _HEX:
            raise Malformed("checksum")
    if int(crc, 16) != crc16(body):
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
    values = []
    for p in parts[1:]:
        v = integer(p)
        if v is None:
            raise Malformed("fields")  # plain integers only: no "+5", " 5", "05", "1_0"
        values.append(v)
    return kind, values


def version_1_line(line):
    """True for a valid line of protocol version 1 (``*`` and the XOR of the body as two
    hex digits): a peer that speaks the old protocol, to be refused by name."""
    line = _strip_newline(line)
    if len(line) < 4 or line[0] != "$" or line[-3] != "*":
        return False
    x = 0
    for ch in line[1:-3]:
        x ^= ord(ch)
    return line[-2:] == "%02X" % x
