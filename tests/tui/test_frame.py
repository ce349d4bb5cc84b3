"""What the step's frame is made of, kept as it was by the work on its time
(issue 29, item 4): the garbage collector waits while a step is drawn and
is on again after its frame."""

from __future__ import annotations

import gc

import pytest

from tests.tui.conftest import make_app

pytestmark = pytest.mark.usefixtures("in_tmp")


@pytest.fixture
def collector_on():
    was = gc.isenabled()
    gc.enable()
    yield
    if was:
        gc.enable()
    else:
        gc.disable()


async def test_the_collector_waits_through_a_step_and_is_on_again_after_its_frame(collector_on):
    app = make_app(show_start=False)
    seen = []
    async with app.run_test(size=(120, 40)) as pilot:
        await pilot.pause()
        tick = app.live.tick
        app.live.tick = lambda *a: (seen.append(gc.isenabled()), tick(*a))[1]
        for _ in range(40):
            app.advance()
            assert not gc.isenabled()  # until the frame is on the screen
            await app.settle()
            await pilot.pause()
            assert gc.isenabled()
    assert seen == [False] * 40
    assert gc.isenabled()


async def test_a_collector_switched_off_elsewhere_stays_off(collector_on):
    app = make_app(show_start=False)
    async with app.run_test(size=(80, 24)) as pilot:
        await pilot.pause()
        gc.disable()
        for _ in range(5):
            app.advance()
            await app.settle()
            await pilot.pause()
            assert not gc.isenabled()
