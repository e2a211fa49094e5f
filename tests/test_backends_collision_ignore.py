"""robot.toml [collision] ignore / drop: declared allowed contacts and dropped shapes, validated
with clear errors."""

from __future__ import annotations

import shutil

import pytest

from laban.backends.robots import get_robot
from laban.lang.errors import LabanError


def test_declared_pairs_are_loaded_with_reasons():
    r = get_robot("icub")
    assert ("head", "chest") in {(a, b) for a, b, _ in r.ignore_contacts}
    assert all(why for _, _, why in r.ignore_contacts)
    assert get_robot("pepper").ignore_contacts == ()


@pytest.mark.parametrize("key,entry,needle", [
    ("ignore", '["head", "chest"]', "[link, link, reason]"),
    ("ignore", '["Head", "no_such_link", "why"]', "no frame 'no_such_link'"),
    ("drop", '["body"]', "[link, reason]"),
    ("drop", '["no_such_link", "why"]', "no frame 'no_such_link'"),
])
def test_bad_entries_name_the_key(tmp_path, key, entry, needle):
    src = get_robot("gesturebot").path
    for f in src.parent.iterdir():
        shutil.copy(f, tmp_path / f.name)
    toml = tmp_path / "robot.toml"
    toml.write_text(toml.read_text() + f"\n[collision]\n{key} = [{entry}]\n")
    with pytest.raises(LabanError) as e:
        get_robot(str(toml))
    assert needle in str(e.value) and f"collision.{key}[0]" in str(e.value)
