"""The served DS345 (``LABGYRO_SIM_GENERATOR``) driven as its manual says: ASCII over RS-232.

Commands end with LF, a query's reply with CR (INSTRUMENTS.md, from the DS345/DS360
manuals). ``generator("FREQ 7", "AMPL 2.0VP")`` sends the settings and then reads
``FREQ?`` back, so they have taken effect when it returns.
"""

import os

import serial


def generator(*commands: str) -> str:
    """Send ``commands``; the reply to a closing ``FREQ?``."""
    with serial.serial_for_url(
        os.environ["LABGYRO_SIM_GENERATOR"], baudrate=9600, stopbits=2, timeout=5
    ) as port:
        for command in commands:
            port.write(command.encode("ascii") + b"\n")
        port.write(b"FREQ?\n")
        return port.read_until(b"\r").decode("ascii").strip()
