"""The stow seat: creep to the cradle, hold at the contact load, tell a slipping drum."""

from spibot.drone.stow_seat import StowSeat, StowSeatParams

FULL_N = 30.0  # robot + case hanging


def test_it_creeps_in_until_the_load_shows_the_cradle_then_holds():
    seat = StowSeat()
    assert seat.speed(0.0, 0.0, 0.0, FULL_N, FULL_N) == -seat.p.creep_speed_mps
    pressed = FULL_N + seat.p.contact_margin_n + 1.0
    assert seat.speed(0.1, -0.003, 0.0, pressed, FULL_N) == 0.0
    assert not seat.seated  # one reading is not a seat: a swing peaks for a moment
    seat.speed(0.1 + seat.p.contact_s, -0.003, 0.0, pressed, FULL_N)
    assert seat.seated and not seat.slipping
    # latched: a swing that unloads the wire does not unseat it, it only presses again
    assert seat.speed(1.0, -0.003, 0.0, FULL_N, FULL_N) == -seat.p.creep_speed_mps
    assert seat.seated


def test_a_load_falling_back_between_presses_still_counts_as_contact():
    seat = StowSeat()
    m = seat.p.contact_margin_n
    for i in range(10):  # a slipping drum: press, the load sinks, press again
        load = FULL_N + (m + 1.0 if i % 2 == 0 else 0.6 * m)
        seat.speed(0.05 * i, -0.003, 0.0, load, FULL_N)
    assert seat.seated


def test_past_the_search_window_without_the_cradle_the_drum_slips_and_it_reels_faster():
    seat = StowSeat()
    p = seat.p
    assert seat.speed(0.0, -(p.search_m - 0.001), 0.0, FULL_N, FULL_N) == -p.creep_speed_mps
    assert not seat.slipping
    assert seat.speed(0.1, -(p.search_m + 0.001), 0.0, FULL_N, FULL_N) == -seat.slip_speed_mps
    assert seat.slipping and not seat.seated


def test_it_gives_up_when_the_whole_line_has_gone_by():
    seat = StowSeat(StowSeatParams(max_overtravel_m=1.0))
    assert seat.speed(0.0, -1.01, 0.0, FULL_N, FULL_N) == 0.0
    assert seat.failed and not seat.seated
