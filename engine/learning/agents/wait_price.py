"""What waiting for the face costs with this user, learned from their presses.

A forced wait at the station (``WaitForFace``) is worth it when what the
face then tells saves more presses than the waiting draws. Two rates, each
from the agent's own steps with this user and a weak prior:

- ``hazard``: presses per step spent waiting (a user annoyed by an agent
  that dwells presses while it waits);
- ``trip_presses``: presses per trip taken with a wrong grip (what waiting
  could save: a wrong trip is pressed, a right one ends in a grasp).

Without a face, a search over ``grips`` tries a wrong grip on
(grips − 1) / (grips + 1) of its trials. So one trial's wait of ``w`` steps
may cost ``w × hazard`` presses and save at most that share of
``trip_presses``: the ``affordable`` wait is the longest whose cost stays
within that bound.
"""

from __future__ import annotations


class WaitPrice:
    #: The prior: steps of waiting seen at ``PRIOR_HAZARD`` presses a step,
    #: and wrong trips seen at ``PRIOR_TRIP_PRESSES`` presses each, before
    #: this user's own (weak: a few episodes outweigh them).
    PRIOR_STEPS = 8.0
    PRIOR_HAZARD = 0.05
    PRIOR_TRIPS = 2.0
    PRIOR_TRIP_PRESSES = 0.8

    def __init__(self, grips: int) -> None:
        self.wrong_share = (grips - 1) / (grips + 1)
        self.wait_steps = 0
        self.wait_presses = 0
        self.trips = 0
        self.pressed_trips = 0
        self.won = 0
        self._waited = False  # the last step was a forced wait
        self._at_station = True
        self._trip_pressed = False

    def see(self, at_station: bool, pressed: bool) -> None:
        """One tick: where the agent is now, and whether this tick brought a press."""
        if self._waited:
            self.wait_steps += 1
            self.wait_presses += pressed
        if self._at_station and not at_station:  # a trip begins
            self.trips += 1
            self._trip_pressed = False
        if not at_station and pressed and not self._trip_pressed:
            self.pressed_trips += 1
            self._trip_pressed = True
        self._at_station = at_station
        self._waited = False

    def waited(self) -> None:
        """The step about to be taken is a forced wait."""
        self._waited = True

    def end_episode(self, won: bool) -> None:
        self.won += won
        self._waited, self._at_station = False, True

    @property
    def hazard(self) -> float:
        return (self.wait_presses + self.PRIOR_HAZARD * self.PRIOR_STEPS) / (self.wait_steps + self.PRIOR_STEPS)

    @property
    def trip_presses(self) -> float:
        wrong = max(self.trips - self.won, 0)
        return min((self.pressed_trips + self.PRIOR_TRIP_PRESSES * self.PRIOR_TRIPS) / (wrong + self.PRIOR_TRIPS), 1.0)

    @property
    def affordable(self) -> int:
        """The longest wait (steps) whose expected presses stay within what it may save."""
        return int(self.wrong_share * self.trip_presses / self.hazard)
