from spibot.core.dwell import Dwell


def test_has_held_is_updates_answer_at_a_later_time():
    d = Dwell(0.5)
    assert not d.has_held(1.0)  # never held
    d.update(1.0, True)
    assert not d.has_held(1.4) and d.has_held(1.5)
    d.update(2.0, False)
    assert not d.has_held(9.0)


def test_has_held_with_zero_duration_needs_the_condition():
    d = Dwell(0.0)
    assert not d.has_held(0.0)
    assert d.update(0.0, True) and d.has_held(0.0)


def test_restart_starts_the_spell_at_t():
    d = Dwell(0.5)
    d.update(0.0, True)
    d.restart(1.0)
    assert d.since == 1.0 and not d.update(1.4, True) and d.update(1.5, True)
    d.reset()
    d.restart(2.0)
    assert d.held_for(2.25) == 0.25
