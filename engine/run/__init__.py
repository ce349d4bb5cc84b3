"""The running of sessions: the one step loop, session records, and the
session builder both front ends use."""
