"""Collision-free key poses: a key pose that self-collides is re-solved (table
alternatives, re-seeded IK, then, where the description allows, tilted targets)."""
from laban.backends.compile import compile_gesture
from laban.backends.robots import get_robot


def test_crossed_forearms_tilted_on_g1():
    # both forearms pointing across the body put G1's wrists into each other
    t = compile_gesture("think_d_high_l", "g1")
    codes = [d.code for d in t.diagnostics]
    assert "ROB-W005" not in codes
    w8 = [d for d in t.diagnostics if d.code == "ROB-W008"]
    assert w8 and all(d.span is not None and 0.5 < d.extra["extra_deg"] <= 15.5 for d in w8)


def test_pepper_tilts_crossed_forearms_and_reports_them_blocked():
    """`please4` crosses Pepper's forearms; tilted off (ROB-W008), the symbols are
    `blocked` in the fidelity report (not counted as reached) and the verifier finds no
    self-collision."""
    from laban.backends.verify import verify_gesture

    limit = get_robot("pepper").collision_tilt_deg
    t = compile_gesture("please4", "pepper")
    w8 = [d for d in t.diagnostics if d.code == "ROB-W008"]
    assert w8 and t.fidelity["blocked"] >= 1
    blocked = [e for e in t.fidelity["per_symbol"] if e["status"] == "blocked"]
    assert blocked and all(0.5 < e["tilt_deg"] <= limit + 0.5 for e in blocked)
    assert verify_gesture("please4", "pepper").collisions == []


def test_torso_turn_moves_a_holding_arm_aside_on_g1():
    # a 30 degree waist turn sweeps G1's hanging hands into its hips
    t = compile_gesture("beat_rotate", "g1")  # the turned key poses re-solved: the hands move with the turn
    codes = [d.code for d in t.diagnostics]
    assert "ROB-W007" not in codes and "ROB-W005" not in codes
    t = compile_gesture("deictic_that_rotate", "g1")  # a 60 degree turn: the right arm swings out and back
    assert "ROB-W007" not in [d.code for d in t.diagnostics]
    assert any(d.code == "ROB-W006" and "aside" in d.extra.get("strategy", "") for d in t.diagnostics)


def test_head_tilted_out_of_a_collision_like_an_arm():
    """A key pose whose head is in the contact: the head is tilted like an arm (it was
    never moved: TIAGo's head looking down stayed in its torso column, verify `body`).
    Pepper's `bad` puts the hands at the face: the head leaves its symbol by a few
    degrees, said at the head's own symbol (ROB-W008, located), and the fidelity report
    counts that symbol `blocked`."""
    t = compile_gesture("bad", "pepper")
    w8 = [d for d in t.diagnostics if d.code == "ROB-W008" and d.extra.get("column") == "head"]
    assert w8 and w8[0].span is not None and (w8[0].span.line, w8[0].span.col) == (13, 15), w8
    assert 0.5 < w8[0].extra["extra_deg"] <= get_robot("pepper").collision_tilt_deg + 0.5
    head = [e for e in t.fidelity["per_symbol"] if e["column"] == "head" and e["line"] == 13]
    assert head and head[0]["status"] == "blocked" and t.fidelity["blocked"] >= 1
