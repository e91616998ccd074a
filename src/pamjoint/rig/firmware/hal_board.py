"""The pamjoint rig firmware's hardware-abstraction layer on an RP2040 board (Raspberry
Pi Pico) under MicroPython; copy protocol.py, device.py, hal_board.py and main.py to the
board.

Wiring (change the pin numbers below to yours):
- an AS5600 magnetic angle sensor on I2C0 (SDA GP4, SCL GP5): the joint's angle;
- an MPU-6050 gyro on the same bus: the joint's rate about its z axis (+-250 deg/s);
- a 0.5-4.5 V pressure transducer on ADC0 (GP26) through a 2:3 divider, full scale
  P_FULL Pa: the activation muscle's pressure;
- the valve's MOSFET gate on GP15;
- the host on the USB serial port (115200 baud is nominal; USB CDC ignores it).
Angles are read relative to the angle at start-up (the pendulum hanging at rest).
"""

import select
import sys
import time

import machine

AS5600, MPU6050 = 0x36, 0x68
P_FULL = 1.0e6  # Pa at 4.5 V
TWO_PI = 6.283185307179586
VALVE_PIN = 15  # the GPIO of the valve's MOSFET


class BoardHAL:
    def __init__(self):
        self.i2c = machine.I2C(0, sda=machine.Pin(4), scl=machine.Pin(5), freq=400000)
        self.i2c.writeto_mem(MPU6050, 0x6B, b"\x00")  # wake up
        self.i2c.writeto_mem(MPU6050, 0x1B, b"\x00")  # +-250 deg/s
        self.adc = machine.ADC(26)
        self.pin = machine.Pin(VALVE_PIN, machine.Pin.OUT, value=0)
        self.poll = select.poll()
        self.poll.register(sys.stdin, select.POLLIN)
        self.buf = ""
        self.t_last = time.ticks_us()
        self.t = 0
        self.zero = self._raw_angle()

    def ticks_us(self):  # a counter that does not wrap (time.ticks_us does)
        now = time.ticks_us()
        self.t += time.ticks_diff(now, self.t_last)
        self.t_last = now
        return self.t

    def sleep_until(self, t_us):
        wait = t_us - self.ticks_us()
        if wait > 0:
            time.sleep_us(wait)

    def _raw_angle(self):
        hi, lo = self.i2c.readfrom_mem(AS5600, 0x0C, 2)
        return ((hi & 0x0F) << 8 | lo) * TWO_PI / 4096

    def read(self):
        a = self._raw_angle() - self.zero
        a = (a + TWO_PI / 2) % TWO_PI - TWO_PI / 2
        hi, lo = self.i2c.readfrom_mem(MPU6050, 0x47, 2)
        raw = hi << 8 | lo
        raw = raw - 65536 if raw > 32767 else raw
        omega = raw / 131.0 * TWO_PI / 360.0
        volts = self.adc.read_u16() * 3.3 / 65535 * 1.5
        return a, omega, max(0.0, (volts - 0.5) / 4.0 * P_FULL)

    def valve(self, on):
        self.pin.value(1 if on else 0)

    def read_line(self):
        while self.poll.poll(0):
            ch = sys.stdin.read(1)
            if ch == "\n":
                line, self.buf = self.buf, ""
                return line
            self.buf = (self.buf + ch)[-128:]
        return None

    def write(self, text):
        sys.stdout.write(text)
