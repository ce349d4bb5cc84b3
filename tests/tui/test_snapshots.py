"""What the screen looks like, at 80x24 and 120x40.

Deterministic: fixed seeds, no timer (the test steps the agent), no wall
clock or frame rates on screen, records under a fixed name in a temporary
folder, and a scripted agent (``conftest.ScriptedAgent``) so the pictures
change when the app does, not when a learner is retuned. Update with
``pytest tests/tui --snapshot-update`` and look at the SVGs before
committing them.
"""

from __future__ import annotations

import pytest

from tests.tui.conftest import screenshot_app
from facevalue.engine.sensor.face_source import NoCamera

pytestmark = pytest.mark.usefixtures("in_tmp")

SIZES = [pytest.param((80, 24), id="80x24"), pytest.param((120, 40), id="120x40")]


async def _steps(pilot, n: int) -> None:
    await pilot.press("enter")  # start
    await pilot.press("p")  # pause: from here on the test steps
    for _ in range(n):
        await pilot.press("n")
    await settle(pilot)


async def settle(pilot) -> None:
    """The plots build their rows in a thread: wait for the last build."""
    await pilot.app.settle()
    await pilot.pause()


@pytest.mark.parametrize("size", SIZES)
def test_start_screen(snap_compare, size):
    assert snap_compare(screenshot_app(), terminal_size=size)


@pytest.mark.parametrize("size", SIZES)
def test_a_few_steps_in(snap_compare, size):
    async def run_before(pilot):
        await _steps(pilot, 12)

    assert snap_compare(screenshot_app(), terminal_size=size, run_before=run_before)


@pytest.mark.parametrize("size", SIZES)
def test_after_feedback(snap_compare, size):
    async def run_before(pilot):
        await _steps(pilot, 3)
        app = pilot.app
        for _ in range(40):  # to a moment away from the station, then press
            if app.session.env.position > 0:
                break
            await pilot.press("n")
        await pilot.press("space")
        await pilot.press("n")
        await settle(pilot)

    assert snap_compare(screenshot_app(), terminal_size=size, run_before=run_before)


@pytest.mark.parametrize("size", SIZES)
def test_help(snap_compare, size):
    async def run_before(pilot):
        await _steps(pilot, 2)
        await pilot.press("question_mark")

    assert snap_compare(screenshot_app(), terminal_size=size, run_before=run_before)


@pytest.mark.parametrize("size", SIZES)
def test_no_camera(snap_compare, size):
    async def run_before(pilot):
        await _steps(pilot, 4)

    assert snap_compare(screenshot_app(user="webcam", face_source=NoCamera("no camera at /dev/video0")), terminal_size=size, run_before=run_before)


@pytest.mark.parametrize("size", SIZES)
def test_end_of_session(snap_compare, size):
    async def run_before(pilot):
        await _steps(pilot, 0)
        app = pilot.app
        while not app.session.finished:
            app.advance()
        await settle(pilot)

    app = screenshot_app(episodes=2, grips=2, objects=2)
    assert snap_compare(app, terminal_size=size, run_before=run_before)


def test_questions_after_a_study_session(snap_compare):
    """The first question after a session (the raw NASA-TLX's first scale, a
    point chosen), over the finished session, at the smallest size."""
    from facevalue.engine.study.config import DEFAULT_CONFIG, parse_config

    app = screenshot_app()
    app.questionnaire = parse_config(DEFAULT_CONFIG).questionnaire

    async def run_before(pilot):
        await _steps(pilot, 0)
        while not pilot.app.session.finished:
            pilot.app.advance()
        await pilot.press("right", "right")
        await settle(pilot)

    assert snap_compare(app, terminal_size=(80, 24), run_before=run_before)
