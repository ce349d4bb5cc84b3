"""The allocation: a Latin square of orders, blocks of participants taking
each of its rows once, and codes drawn from a secret seed."""

from __future__ import annotations

from collections import Counter
from itertools import pairwise

import pytest

from facevalue.engine.study.allocation import Allocation, latin_square
from facevalue.engine.study.config import parse_config

CONDITIONS = {2: ("face-sarsa", "task-sarsa"), 3: ("face-sarsa", "task-sarsa", "face-ac"),
              4: ("face-sarsa", "task-sarsa", "face-ac", "task-ac")}


def config(k: int, order: str = "balanced"):
    return parse_config(f'[study]\norder = "{order}"\n'
                        + "".join(f'[[conditions]]\nagent = "{a}"\n' for a in CONDITIONS[k]))


@pytest.mark.parametrize("k", [2, 3, 4, 5, 6])
def test_the_square_balances_positions_and_what_follows_what(k):
    rows = latin_square(k)
    assert all(sorted(row) == list(range(k)) for row in rows)
    assert len(rows) == (k if k % 2 == 0 else 2 * k)
    for position in range(k):  # each condition equally often at each position
        assert len(set(Counter(row[position] for row in rows).values())) == 1
    follows = Counter(pair for row in rows for pair in pairwise(row))
    assert len(follows) == k * (k - 1) and len(set(follows.values())) == 1


def test_two_conditions_are_ab_and_ba():
    assert sorted(latin_square(2)) == [[0, 1], [1, 0]]


@pytest.mark.parametrize("k", [2, 3, 4])
def test_each_block_of_participants_takes_every_order_once(k):
    c = config(k)
    allocation = Allocation.draw(c)
    rows = len(latin_square(k))
    orders = [tuple(allocation.order(c, slot)) for slot in range(3 * rows)]
    for block in range(3):
        assert len(set(orders[block * rows:(block + 1) * rows])) == rows
    assert allocation.order(c, 5) == allocation.order(c, 5)  # the same participant, the same order


def test_random_orders_are_permutations_of_the_codes():
    c = config(3, "random")
    allocation = Allocation.draw(c)
    orders = [allocation.order(c, slot) for slot in range(30)]
    assert all(sorted(o) == ["A", "B", "C"] for o in orders) and len({tuple(o) for o in orders}) > 1


def test_the_seed_is_secret_and_the_codes_are_not_the_configs_order():
    c = config(2)
    draws = [Allocation.draw(c) for _ in range(40)]
    assert len({d.seed for d in draws}) == 40 and all(d.seed.bit_length() > 64 for d in draws[:5])
    # which condition is A is drawn: both ways occur (the chance they would not is 2^-39)
    assert {d.codes["A"] for d in draws} == {0, 1}
    assert all(sorted(d.codes.values()) == [0, 1] for d in draws)


def test_the_allocation_round_trips_and_gives_each_participant_one_seed():
    c = config(2)
    allocation = Allocation.draw(c)
    again = Allocation.from_json(allocation.to_json())
    assert again == allocation
    assert again.session_seed(3) == allocation.session_seed(3) != allocation.session_seed(4)
    assert "sarsa" not in str(allocation.to_json())  # codes map to the config's indices, never to names
