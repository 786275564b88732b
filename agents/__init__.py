"""Agents: sans-I/O leader/follower logic, the mission state machine, transports and the CLI."""
