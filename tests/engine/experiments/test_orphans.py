"""A pilot killed outright (``kill -9``) leaves no process behind: its pool's
workers, its fork server and multiprocessing's resource tracker all end."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time


def processes() -> dict[int, tuple[int, str, str]]:
    """Every process: its parent, state and command line."""
    found = {}
    for name in os.listdir("/proc"):
        if not name.isdigit():
            continue
        try:
            with open(f"/proc/{name}/stat", encoding="utf-8") as f:
                stat = f.read()
            with open(f"/proc/{name}/cmdline", "rb") as f:
                command = f.read().replace(b"\0", b" ").decode(errors="replace")
        except OSError:  # ended meanwhile
            continue
        state, parent = stat[stat.rindex(")") + 2:].split()[:2]
        found[int(name)] = (int(parent), state, command)
    return found


def family(pid: int) -> dict[int, str]:
    """The descendants of ``pid`` and their command lines."""
    table, found, frontier = processes(), {}, {pid}
    while frontier:
        children = {p: c for p, (parent, _, c) in table.items() if parent in frontier and p not in found}
        found.update(children)
        frontier = set(children)
    return found


def living(pids) -> set[int]:
    table = processes()
    return {p for p in pids if p in table and table[p][1] != "Z"}  # a zombie has ended


def test_a_killed_pilot_leaves_no_worker_fork_server_or_tracker_running(tmp_path):
    env = {**os.environ, "COLUMNS": "120"}
    env.pop("DASK_SCHEDULER_ADDRESS", None)
    pilot = subprocess.Popen([sys.executable, "-m", "facevalue", "pilot", "infinite", "--users", "100", "--workers", "2",
                              "--json"], cwd=tmp_path, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    children: dict[int, str] = {}
    try:
        deadline = time.monotonic() + 60
        while True:  # until both workers run: the fork server's two children
            children = family(pilot.pid)
            servers = [p for p, command in children.items() if "forkserver" in command and
                       processes().get(p, (0,))[0] == pilot.pid]
            if servers and len([p for p in children if processes().get(p, (0,))[0] == servers[0]]) >= 2:
                break
            assert pilot.poll() is None, pilot.stderr.read().decode()
            assert time.monotonic() < deadline, f"no workers after 60 s: {children}"
            time.sleep(0.05)
        children = family(pilot.pid)
        assert any("resource_tracker" in command for command in children.values())
        os.kill(pilot.pid, signal.SIGKILL)
        pilot.wait()
        deadline = time.monotonic() + 5
        while living(children) and time.monotonic() < deadline:
            time.sleep(0.05)
        left = {p: children[p] for p in living(children)}
        assert not left, f"still running 5 s after kill -9 of the pilot: {left}"
    finally:  # nothing of this test's left running, whatever failed
        for p in living({**children, **family(pilot.pid)}):
            os.kill(p, signal.SIGKILL)
        if pilot.poll() is None:
            pilot.kill()
        pilot.stderr.close()
