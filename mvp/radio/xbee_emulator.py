"""A software XBee Series 1 on a pseudo-terminal, to test XBee set-up and links without the module.

:class:`EmulatedXBee` opens a pty pair and plays the module on the master side;
programs open :attr:`EmulatedXBee.port` like a USB adapter. It models what the
set-up code depends on:

- the serial speed: it reads the speed the program set on the port (the pty's
  termios) and hears garbage unless it equals the module's ``ATBD`` baud;
- transparent mode: bytes are "sent over the air" (collected in :attr:`air`);
- command mode: entered by guard time, ``+++``, guard time (``OK``); ``AT`` commands
  with hex parameters answer ``OK``, a value, or ``ERROR``; ``ATWR`` saves, ``ATCN``
  leaves and applies a new baud; command mode times out after ``command_timeout_s``;
- a dead module (``silent=True``) answers nothing.

Example
-------
>>> with EmulatedXBee(guard_time_s=0.1) as xbee:
...     configure(xbee.port, XBeeSettings(channel=0x10), guard_time_s=0.15)   # doctest: +SKIP
"""

from __future__ import annotations

import os
import select
import termios
import threading
import time
import tty
from types import MappingProxyType

from .xbee import BAUD_CODES, CHANNELS

__all__ = ["EmulatedXBee"]

_SPEEDS = MappingProxyType({getattr(termios, f"B{b}"): b for b in BAUD_CODES if hasattr(termios, f"B{b}")})
_LIMITS = MappingProxyType({"CH": CHANNELS, "ID": (0, 0xFFFF), "BD": (0, 7), "DH": (0, 0xFFFFFFFF),
                            "DL": (0, 0xFFFFFFFF), "MY": (0, 0xFFFF), "GT": (2, 0xCE4), "CT": (2, 0xFFFF)})
_DEFAULTS = MappingProxyType({"CH": 0x0C, "ID": 0x3332, "BD": 3, "DH": 0, "DL": 0, "MY": 0, "GT": 0x3E8,
                              "CT": 0x64})


class EmulatedXBee:
    """Play an XBee S1 on a pty; use as a context manager (starts and stops its thread).

    Parameters
    ----------
    guard_time_s : float
        The module's guard time (real modules: ``ATGT`` = 1 s).
    command_timeout_s : float
        Command mode ends after this long without a command (real modules: 10 s).
    silent : bool
        Never answer (an unpowered or missing module).
    channels : (int, int)
        Accepted ``ATCH`` range (0x0C..0x17 models an XBee-PRO S1).
    baud : int
        The module's serial speed at start (factory default 9600).
    """

    def __init__(self, guard_time_s: float = 0.1, command_timeout_s: float = 10.0, silent: bool = False,
                 channels: tuple[int, int] = CHANNELS, baud: int = 9600) -> None:
        self.guard_time_s = guard_time_s
        self.command_timeout_s = command_timeout_s
        self.silent = silent
        self.channels = channels
        self.flash = dict(_DEFAULTS, BD=BAUD_CODES[baud])
        self.params = dict(self.flash)
        self.air = bytearray()
        """Bytes sent over the air in transparent mode."""
        self.log: list[str] = []
        """Commands received in command mode, in order."""
        self.command_mode = False
        self._active_bd = self.params["BD"]
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        self.port = os.ttyname(self._slave)
        """Path of the port a program opens (like /dev/ttyUSB0)."""
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="emulated-xbee", daemon=True)

    # -- lifecycle --------------------------------------------------------------------------------

    def __enter__(self) -> "EmulatedXBee":
        self._thread.start()
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    def close(self) -> None:
        """Stop the thread and close the pty."""
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(timeout=5)
        for fd in (self._master, self._slave):
            try:
                os.close(fd)
            except OSError:
                pass

    @property
    def baud(self) -> int:
        """The module's current serial speed."""
        return {v: k for k, v in BAUD_CODES.items()}[self.params["BD"] if not self.command_mode else self._active_bd]

    # -- the module -------------------------------------------------------------------------------

    def _host_baud(self) -> int | None:
        try:
            return _SPEEDS.get(termios.tcgetattr(self._master)[4])
        except termios.error:
            return None

    def _send(self, text: str) -> None:
        if not self.silent:
            os.write(self._master, text.encode("ascii"))

    def _run(self) -> None:
        last_rx = time.monotonic() - 10.0
        pluses = 0  # '+' characters seen after a guard time of silence
        plus_start = 0.0
        line = bytearray()
        last_command = 0.0
        while not self._stop.is_set():
            now = time.monotonic()
            if pluses == 3 and now - last_rx >= self.guard_time_s:
                pluses = 0
                self.command_mode = True
                last_command = now
                self._send("OK\r")
            if self.command_mode and now - last_command > self.command_timeout_s:
                self.command_mode = False
            try:
                ready, _, _ = select.select([self._master], [], [], 0.005)
            except (OSError, ValueError):
                return
            if not ready:
                continue
            try:
                data = os.read(self._master, 4096)
            except OSError:
                return
            now = time.monotonic()
            baud = {v: k for k, v in BAUD_CODES.items()}[self._active_bd]
            if self._host_baud() != baud:
                # wrong speed: the UART hears framing errors; nothing makes sense to the module
                last_rx = now
                pluses = 0
                continue
            for byte in data:
                if self.command_mode:
                    if byte == 0x0D:
                        last_command = now
                        self._command(line.decode("ascii", "replace").strip())
                        line.clear()
                    else:
                        line.append(byte)
                    continue
                if byte == ord("+") and (pluses == 0 and now - last_rx >= self.guard_time_s
                                         or 0 < pluses < 3 and now - plus_start < self.guard_time_s):
                    if pluses == 0:
                        plus_start = now
                    pluses += 1
                else:
                    if pluses:
                        self.air += b"+" * pluses
                    pluses = 0
                    self.air.append(byte)
                last_rx = now

    def _command(self, text: str) -> None:
        self.log.append(text)
        upper = text.upper()
        if not upper.startswith("AT"):
            self._send("ERROR\r")
            return
        name, arg = upper[2:4], upper[4:].strip()
        if name == "CN" and not arg:
            # the state changes before the reply, so a host that has read the OK sees the module as it is now
            self.command_mode = False
            self._active_bd = self.params["BD"]  # a new baud applies on leaving command mode
            self._send("OK\r")
            return
        if name == "WR" and not arg:
            self.flash = dict(self.params)
            self._send("OK\r")
            return
        if name == "RE" and not arg:
            self.params = dict(_DEFAULTS)
            self._send("OK\r")
            return
        if name not in _LIMITS:
            self._send("ERROR\r")
            return
        if not arg:
            self._send(f"{self.params[name]:X}\r")
            return
        try:
            value = int(arg, 16)
        except ValueError:
            self._send("ERROR\r")
            return
        lo, hi = self.channels if name == "CH" else _LIMITS[name]
        if not lo <= value <= hi:
            self._send("ERROR\r")
            return
        self.params[name] = value
        self._send("OK\r")
