"""The protocol as a DBC database (cantools), for CAN tools: candump decoding, bus analysers.

Built from the C header's constants (through pyfc.can.codec), never from
hand-copied numbers:

  SYNC             SYNC_ID, 1 byte: Counter
  REFERENCE_<p>    REFERENCE_ID + p: yr_d<3p+k> (y_r^(3p+k), int16 LE * reference_lsb),
                   Counter (bit 48), CRC (bit 56)
  STATE_<a>_<p>    STATE_ID + PART_STRIDE p + a: x<3p+k+1> of agent a (int16 LE * state_lsb),
                   Counter, CRC

The CRC signal is the protocol's CRC-8 SAE J1850 over the ID and bytes 0..6;
a DBC cannot express a check, so the database only names it (comments) and
tools show it as a plain 8-bit value.

The shipped files pyfc_example1.dbc / pyfc_example2.dbc are this module's
output for the paper's examples; regenerate them with
``python -m pyfc.can.dbc example1 -o pyfc/can/pyfc_example1.dbc``.
"""
from __future__ import annotations

import argparse
import pathlib
import sys

from cantools.database import Database, Message, Node, Signal
from cantools.database.conversion import BaseConversion

from . import codec

#: shipped DBC file -> the scenario it is generated from
SHIPPED = {"pyfc_example1.dbc": "example1", "pyfc_example2.dbc": "example2"}

MASTER = "MASTER"
CRC_COMMENT = ("CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xorout 0xFF, no reflection) over "
               "[ID & 0xFF, (ID >> 8) & 0x07] + data bytes 0..6")
_VALUE_BITS = 16
_COUNTER_START = 8 * 2 * codec.VALUES_PER_FRAME  # after the int16 values: bit 48
_CRC_START = _COUNTER_START + 8  # bit 56
_LENGTH = 8  # bytes of a value frame
_INT16_MIN, _INT16_MAX = -(1 << (_VALUE_BITS - 1)), (1 << (_VALUE_BITS - 1)) - 1


def agent_node(agent: int) -> str:
    return f"AGENT_{agent}"


def _value(name: str, k: int, lsb: float, comment: str) -> Signal:
    return Signal(name, start=_VALUE_BITS * k, length=_VALUE_BITS, byte_order="little_endian",
                  is_signed=True, conversion=BaseConversion.factory(scale=lsb, offset=0.0),
                  minimum=_INT16_MIN * lsb, maximum=_INT16_MAX * lsb, comment=comment)


def _counter(start: int) -> Signal:
    return Signal("Counter", start=start, length=8, byte_order="little_endian", is_signed=False,
                  minimum=0, maximum=255, comment="tick counter modulo 256")


def _crc() -> Signal:
    return Signal("CRC", start=_CRC_START, length=8, byte_order="little_endian", is_signed=False,
                  minimum=0, maximum=255, comment=CRC_COMMENT)


def _value_message(frame_id: int, name: str, names: list[str], describe, lsb: float, what: str,
                   sender: str) -> Message:
    signals = [_value(nm, k, lsb, f"{describe(nm)}; value = raw int16 * {lsb!r}") for k, nm in enumerate(names)]
    signals += [_counter(_COUNTER_START), _crc()]
    return Message(frame_id=frame_id, name=name, length=_LENGTH, signals=signals, senders=[sender],
                   comment=f"{what}; byte 7 is the {CRC_COMMENT}")


def database(n_agents: int, order: int, state_lsb: float = codec.DEFAULT_LSB,
             reference_lsb: float = codec.DEFAULT_LSB) -> Database:
    """The frames a network of n_agents agents of order `order` sends."""
    n_agents, order = int(n_agents), int(order)
    if not 1 <= n_agents <= codec.MAX_AGENT:
        raise ValueError(f"n_agents must be in 1..{codec.MAX_AGENT} (got {n_agents})")
    ref_parts, state_parts = codec.parts(order + 1), codec.parts(order)
    if order < 1 or ref_parts == 0 or state_parts == 0:
        raise ValueError(f"order must be in 1..{codec.VALUES_PER_FRAME * 2 - 1} (got {order})")
    codec.Codec(state_lsb, reference_lsb)  # the C core's check of the lsb values
    per = codec.VALUES_PER_FRAME
    messages = [Message(frame_id=codec.SYNC_ID, name="SYNC", length=1, signals=[_counter(0)],
                        senders=[MASTER], comment="start of a tick; no CRC")]
    for part in range(ref_parts):
        names = [f"yr_d{j}" for j in range(per * part, min(per * (part + 1), order + 1))]
        messages.append(_value_message(codec.REFERENCE_ID + part, f"REFERENCE_{part}", names,
                                       lambda nm: f"derivative {nm[4:]} of the reference y_r",
                                       float(reference_lsb), f"reference part {part}", MASTER))
    for agent in range(1, n_agents + 1):
        for part in range(state_parts):
            names = [f"x{j + 1}" for j in range(per * part, min(per * (part + 1), order))]
            messages.append(_value_message(codec.STATE_ID + codec.PART_STRIDE * part + agent,
                                           f"STATE_{agent}_{part}", names,
                                           lambda nm, a=agent: f"state {nm} of agent {a}", float(state_lsb),
                                           f"state part {part} of agent {agent}", agent_node(agent)))
    nodes = [Node(MASTER, comment="sends SYNC and the reference")]
    nodes += [Node(agent_node(a), comment=f"agent {a}") for a in range(1, n_agents + 1)]
    return Database(messages=messages, nodes=nodes, version="")


def dbc_text(n_agents: int, order: int, state_lsb: float = codec.DEFAULT_LSB,
             reference_lsb: float = codec.DEFAULT_LSB) -> str:
    return database(n_agents, order, state_lsb, reference_lsb).as_dbc_string()


def for_scenario(scenario, state_lsb: float = codec.DEFAULT_LSB,
                 reference_lsb: float = codec.DEFAULT_LSB) -> Database:
    """The database of a pyfc.scenario.Scenario (or a shipped scenario's name)."""
    if isinstance(scenario, str):
        from .. import scenario as _scenario
        scenario = _scenario.load(scenario)
    return database(scenario.n_agents, scenario.order, state_lsb, reference_lsb)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pyfc.can.dbc", description="Write the DBC of a scenario.")
    ap.add_argument("scenario", help="shipped scenario name or TOML path")
    ap.add_argument("-o", "--output", help="file to write (default: stdout)")
    ap.add_argument("--state-lsb", type=float, default=codec.DEFAULT_LSB)
    ap.add_argument("--reference-lsb", type=float, default=codec.DEFAULT_LSB)
    a = ap.parse_args(argv)
    text = for_scenario(a.scenario, a.state_lsb, a.reference_lsb).as_dbc_string()
    if a.output:
        pathlib.Path(a.output).write_text(text, newline="")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
