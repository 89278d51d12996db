"""Agents over CAN: the protocol's codec (C), links, faults, transports, SIL."""
