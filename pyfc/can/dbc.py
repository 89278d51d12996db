"""The protocol as a DBC database (cantools), for CAN tools: candump decoding, bus analysers.

Built from the C core's layout of the scenario's encoding (through pyfc.can.codec),
never from hand-copied numbers:

  SYNC             SYNC_ID, 1 byte: Counter
  REFERENCE_<p>    REFERENCE_ID + p: yr_d<j> (y_r^(j)), Counter, CRC
  STATE_<a>_<p>    STATE_ID + PART_STRIDE p + a: x<j> of agent a, Counter, CRC
  SENSOR_<a>       SENSOR_ID + a (with pil=True): x<j> of agent a as float32, Counter, CRC (CAN FD)
  ACTUATOR_<a>     ACTUATOR_ID + a (with pil=True): qu, u of agent a as float32, Counter, CRC (CAN FD)

Value signals: int16 or int24 little-endian, signed, scale = the value's lsb, with
the reserved code (-2^15 or -2^23) named "OutOfRange" (a value table); or IEEE-754
float32 (SIG_VALTYPE_ 1) in a CAN FD message (VFrameFormat StandardCAN_FD, BusType
"CAN FD"). Counter follows the values; CRC sits in the last byte (classic: CRC-8 SAE
J1850) or the last two bytes (FD: CRC-16/CCITT-FALSE, little-endian), over the ID
and every byte before it. A DBC cannot express a check, so the database only names
it (comments) and tools show it as a plain value.

The shipped files pyfc_example1.dbc / pyfc_example2.dbc are this module's output
for those scenarios (with their [can] encodings); regenerate them with
``python -m pyfc.can.dbc example1 -o pyfc/can/pyfc_example1.dbc``.
"""
from __future__ import annotations

import argparse
import collections
import pathlib
import sys

from cantools.database import Database, Message, Node, Signal
from cantools.database.can.formats.dbc.dbc_attribute import DbcAttribute
from cantools.database.can.formats.dbc.dbc_attribute_definition import DbcAttributeDefinition
from cantools.database.can.formats.dbc.dbc_specifics import DbcSpecifics
from cantools.database.conversion import BaseConversion

from . import codec
from .encoding import BITS, DEFAULT, ENCODINGS, Encoding, Group

#: shipped DBC file -> the scenario it is generated from
SHIPPED = {"pyfc_example1.dbc": "example1", "pyfc_example2.dbc": "example2"}

MASTER = "MASTER"
CRC8_COMMENT = ("CRC-8 SAE J1850 (poly 0x1D, init 0xFF, xorout 0xFF, no reflection) over "
                "[ID & 0xFF, (ID >> 8) & 0x07] + every data byte before it")
CRC16_COMMENT = ("CRC-16/CCITT-FALSE (poly 0x1021, init 0xFFFF, xorout 0, no reflection; AUTOSAR E2E "
                 "profile 5's CRC), little-endian, over [ID & 0xFF, (ID >> 8) & 0x07] + every data byte before it")
OUT_OF_RANGE = "OutOfRange"


def agent_node(agent: int) -> str:
    return f"AGENT_{agent}"


def _value(name: str, k: int, group: Group, lsb: float, per_frame_bytes: int, comment: str) -> Signal:
    start = 8 * per_frame_bytes * k
    if group.encoding == "float32":
        return Signal(name, start=start, length=32, byte_order="little_endian", is_signed=True,
                      conversion=BaseConversion.factory(is_float=True),
                      comment=f"{comment}; IEEE-754 binary32, 0xFFFFFFFF (NaN) = not available")
    bits = BITS[group.encoding]
    top = 2 ** (bits - 1) - 1
    return Signal(name, start=start, length=bits, byte_order="little_endian", is_signed=True,
                  conversion=BaseConversion.factory(scale=lsb, offset=0.0, choices={-top - 1: OUT_OF_RANGE}),
                  minimum=-top * lsb, maximum=top * lsb,
                  comment=f"{comment}; value = raw int{bits} * {lsb!r}; raw {-top - 1} = out of range (not available)")


def _counter(start: int) -> Signal:
    return Signal("Counter", start=start, length=8, byte_order="little_endian", is_signed=False,
                  minimum=0, maximum=255, comment="tick counter modulo 256")


def _crc(fd: bool, length: int) -> Signal:
    bits = 16 if fd else 8
    return Signal("CRC", start=8 * length - bits, length=bits, byte_order="little_endian", is_signed=False,
                  minimum=0, maximum=2**bits - 1, comment=CRC16_COMMENT if fd else CRC8_COMMENT)


def _value_messages(cg, group: Group, frame_id, name: str, names: list[str], describe, what: str,
                    sender: str) -> list[Message]:
    """The frames of one group: cg is the C core's fc_can_group."""
    per, n, length, fd = cg.per_frame, cg.layout.n_values, cg.dlc, bool(cg.fd)
    width = 4 if fd else BITS[group.encoding] // 8
    out = []
    for part in range(cg.parts):
        first = part * per
        count = min(per, n - first)
        signals = [_value(names[first + k], k, group, cg.layout.lsb[first + k], width, describe(names[first + k]))
                   for k in range(count)]
        signals += [_counter(8 * width * per), _crc(fd, length)]
        out.append(Message(frame_id=frame_id(part), name=f"{name}_{part}",
                           length=length, signals=signals, senders=[sender], is_fd=fd,
                           comment=f"{what} part {part}; the last {'two bytes are' if fd else 'byte is'} the "
                                   f"{CRC16_COMMENT if fd else CRC8_COMMENT}"))
    return out


HOST = "PLANT_HOST"


def _pil_messages(n_agents: int, order: int) -> list[Message]:
    """The processor-in-the-loop frames (docs/pil.md): float32 groups on CAN FD, laid out by the C core."""
    ffi = codec.Codec.default_ffi()
    f32 = Group("float32")
    out = []
    for agent in range(1, n_agents + 1):
        for kind, names, sender, what in (("SENSOR", [f"x{j + 1}" for j in range(order)], HOST,
                                           f"plant state of agent {agent}, host -> agent (PIL)"),
                                          ("ACTUATOR", ["qu", "u"], agent_node(agent),
                                           f"q(u) and u of agent {agent}'s step, agent -> host (PIL)")):
            lay = ffi.new("fc_can_layout *", {"encoding": ENCODINGS["float32"], "n_values": len(names)})
            cdc = ffi.new("fc_can_codec *")
            codec.check(codec.lib.fc_can_codec_init(cdc, lay, lay), "PIL frame layout")
            base = codec.SENSOR_ID if kind == "SENSOR" else codec.ACTUATOR_ID
            msgs = _value_messages(cdc.state, f32, lambda p, a=agent, b=base: b + a, f"{kind}_{agent}", names,
                                   lambda nm, w=what: f"{nm}: {w}", what, sender)
            msgs[0].name = f"{kind}_{agent}"
            out += msgs
    return out


def database(n_agents: int, order: int, encoding: Encoding = DEFAULT, pil: bool = False) -> Database:
    """The frames a network of n_agents agents of order `order` sends under `encoding`; with pil,
    also every agent's sensor and actuator frames (processor-in-the-loop, docs/pil.md)."""
    n_agents, order = int(n_agents), int(order)
    if not 1 <= n_agents <= codec.MAX_AGENT:
        raise ValueError(f"n_agents must be in 1..{codec.MAX_AGENT} (got {n_agents})")
    cdc = codec.Codec(order, encoding)  # the C core's check of the layout; order in 1..4
    c = cdc._c
    messages = [Message(frame_id=codec.SYNC_ID, name="SYNC", length=1, signals=[_counter(0)],
                        senders=[MASTER], comment="start of a tick; no CRC")]
    ref = _value_messages(c.reference, encoding.reference, lambda p: codec.REFERENCE_ID + p, "REFERENCE",
                          [f"yr_d{j}" for j in range(order + 1)], lambda nm: f"derivative {nm[4:]} of the reference y_r",
                          "reference", MASTER)
    messages += ref
    for agent in range(1, n_agents + 1):
        msgs = _value_messages(c.state, encoding.state, lambda p, a=agent: codec.STATE_ID + codec.PART_STRIDE * p + a,
                               f"STATE_{agent}", [f"x{j + 1}" for j in range(order)],
                               lambda nm, a=agent: f"state {nm} of agent {a}", f"state of agent {agent}",
                               agent_node(agent))
        messages += msgs
    nodes = [Node(MASTER, comment="sends SYNC and the reference")]
    nodes += [Node(agent_node(a), comment=f"agent {a}") for a in range(1, n_agents + 1)]
    if pil:
        messages += _pil_messages(n_agents, order)
        nodes.append(Node(HOST, comment="runs the plant of an agent under test (processor-in-the-loop)"))
    specifics = None
    if cdc.fd or pil:
        bus_type = DbcAttributeDefinition("BusType", default_value="CAN", kind=None, type_name="STRING")
        specifics = DbcSpecifics(attributes=collections.OrderedDict(BusType=DbcAttribute("CAN FD", bus_type)),
                                 attribute_definitions=collections.OrderedDict(BusType=bus_type))
    return Database(messages=messages, nodes=nodes, version="", dbc_specifics=specifics)


def dbc_text(n_agents: int, order: int, encoding: Encoding = DEFAULT, pil: bool = False) -> str:
    return database(n_agents, order, encoding, pil).as_dbc_string()


def for_scenario(scenario, encoding: Encoding | None = None, pil: bool = False) -> Database:
    """The database of a pyfc.scenario.Scenario (or a shipped scenario's name), with its [can] encoding."""
    if isinstance(scenario, str):
        from .. import scenario as _scenario
        scenario = _scenario.load(scenario)
    return database(scenario.n_agents, scenario.order, scenario.can if encoding is None else encoding, pil)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m pyfc.can.dbc", description="Write the DBC of a scenario.")
    ap.add_argument("scenario", help="shipped scenario name or TOML path")
    ap.add_argument("-o", "--output", help="file to write (default: stdout)")
    ap.add_argument("--state-encoding", choices=sorted(ENCODINGS), help="override the scenario's")
    ap.add_argument("--state-lsb", type=float, help="override the scenario's (every state)")
    ap.add_argument("--reference-encoding", choices=sorted(ENCODINGS), help="override the scenario's")
    ap.add_argument("--reference-lsb", type=float, help="override the scenario's (every derivative)")
    ap.add_argument("--pil", action="store_true", help="add the sensor and actuator frames (docs/pil.md)")
    a = ap.parse_args(argv)
    from .. import scenario as _scenario
    sc = _scenario.load(a.scenario)
    enc = sc.can.override(a.state_encoding, a.state_lsb, a.reference_encoding, a.reference_lsb)
    text = for_scenario(sc, enc, a.pil).as_dbc_string()
    if a.output:
        pathlib.Path(a.output).write_text(text, newline="")
    else:
        sys.stdout.write(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
