"""Every misuse raises a DroneError subclass with a message a student can act on."""

from __future__ import annotations

import math

import pytest

from client_api import (
    AlreadyFlyingError,
    DroneCrashedError,
    DroneError,
    GeofenceError,
    InvalidValueError,
    LinkLostError,
    NotFlyingError,
    Show,
    SpeedLimitError,
)


@pytest.fixture
def show() -> Show:
    return Show.local(n_drones=2, seed=2, fidelity="kinematic")


@pytest.fixture
def flying(show):
    d = show.connect(0)
    d.takeoff(2.0)
    return d


def test_goto_before_takeoff(show):
    with pytest.raises(NotFlyingError, match="takeoff"):
        show.connect(0).goto(1.0, 1.0, 2.0, speed=1.0)


def test_land_before_takeoff(show):
    with pytest.raises(NotFlyingError):
        show.connect(0).land()


def test_takeoff_while_flying(flying):
    with pytest.raises(AlreadyFlyingError):
        flying.takeoff(3.0)


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_non_finite_coordinates(flying, bad):
    with pytest.raises(InvalidValueError):
        flying.goto(bad, 0.0, 2.0, speed=1.0)


def test_non_number_coordinate(flying):
    with pytest.raises(InvalidValueError, match="x='east'"):
        flying.goto("east", 0.0, 2.0)


def test_target_outside_the_geofence(flying):
    with pytest.raises(GeofenceError, match="geofence"):
        flying.goto(5000.0, 0.0, 2.0, speed=2.0)


@pytest.mark.parametrize("speed", [50.0, 0.0, -1.0])
def test_speed_not_within_the_drone_limits(flying, speed):
    with pytest.raises(SpeedLimitError):
        flying.goto(3.0, 0.0, 2.0, speed=speed)


@pytest.mark.parametrize("rgb", [(256, 0, 0), (0, -1, 0), (0, 0, 1000)])
def test_led_values_outside_0_255(show, rgb):
    with pytest.raises(InvalidValueError, match="0"):
        show.connect(0).set_led(*rgb)


def test_led_value_that_is_not_an_int(show):
    with pytest.raises(InvalidValueError, match="int"):
        show.connect(0).set_led(0.5, 0, 0)


def test_unknown_led_effect(show):
    with pytest.raises(InvalidValueError, match="sparkle"):
        show.connect(0).set_led(10, 10, 10, effect="sparkle")


def test_refused_commands_change_nothing(flying, show):
    before = show.time_s
    with pytest.raises(DroneError):
        flying.goto(math.nan, 0, 2, speed=1)
    assert show.time_s == before
    flying.goto(1.0, 1.0, 2.0, speed=1.0)  # the drone still takes good commands
    assert flying.get_position()[:2] == pytest.approx((1.0, 1.0), abs=0.1)


def test_commands_to_a_crashed_drone(show):
    a, b = show.connect(0), show.connect(1)
    with show.parallel():
        a.takeoff(3.0)
        b.takeoff(3.0)
    (ax, ay, _), (bx, by, _) = a.get_position(), b.get_position()
    with pytest.raises(DroneCrashedError):
        with show.parallel():
            a.goto(bx, by, 3.0, speed=3.0)
            b.goto(ax, ay, 3.0, speed=3.0)
    for d in (a, b):
        with pytest.raises(DroneCrashedError, match="crashed"):
            d.goto(0.0, 0.0, 3.0, speed=1.0)
        with pytest.raises(DroneCrashedError):
            d.set_led(1, 2, 3, wait=True)
    # commands a crash dropped are not link failures
    assert show.finish().link["failed"].sum() == 0


def test_a_command_the_link_cannot_deliver():
    show = Show.local(n_drones=1, seed=1, fidelity="kinematic", link={"loss_prob": 1.0})
    with pytest.raises(LinkLostError, match="tr"):
        show.connect(0).takeoff(2.0)


def test_a_non_blocking_command_that_fails_is_reported_at_the_next_blocking_call():
    show = Show.local(n_drones=1, seed=1, fidelity="kinematic", link={"loss_prob": 1.0})
    show.connect(0).set_led(255, 0, 0)  # returns at once; the link will lose it
    with pytest.raises(LinkLostError):
        show.sleep(10.0)
