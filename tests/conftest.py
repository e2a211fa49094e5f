"""Fixtures shared by test modules."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable

import pytest

# MuJoCo fixes its GL backend when it is first imported, and some test modules import it
# before laban does (laban's own imports choose EGL first: simmodel.select_gl). Without
# this, which backend a rendering test gets would depend on which tests ran before it in
# the same worker: GLFW, with no display, cannot render.
os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] != "glfw":
    os.environ.setdefault("PYOPENGL_PLATFORM", os.environ["MUJOCO_GL"])


@pytest.fixture(scope="session")
def shared_pieces(tmp_path_factory) -> Callable[[Path], None]:
    """Link a test's cache folder (its ``LABAN_CACHE_DIR``) to one convex-decomposition
    cache (``backends.pieces``) for the whole session: ``shared_pieces(cache)``. The
    entries are keyed by the placed meshes and the algorithm's version, so a test that
    decomposes a model another test decomposed reads the same pieces instead of spending
    10-20 s on them again; the test's other caches (seed tables, compiles) stay its own."""
    shared = tmp_path_factory.mktemp("pieces")

    def link(cache: Path) -> None:
        cache.mkdir(parents=True, exist_ok=True)
        (cache / "pieces").symlink_to(shared, target_is_directory=True)

    return link


@pytest.fixture(scope="session")
def pr2(tmp_path_factory, shared_pieces):
    """PR2 as `robots init` drafts it (its seed table from tests/fixtures/backends/erd_seeds)
    and its cache folder: ``robot, cache`` (a test sets ``LABAN_CACHE_DIR`` to ``cache``).
    One per test worker for every module that uses it: the init costs seconds."""
    import shutil

    from laban.backends.robots import get_robot
    from laban.backends.robots.description import example_robot_data_dir
    from laban.backends.robots.init import init_robot

    cache = tmp_path_factory.mktemp("pr2") / "cache"
    shutil.copytree(Path(__file__).parent / "fixtures" / "backends" / "erd_seeds", cache / "seeds")
    shared_pieces(cache)
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("LABAN_CACHE_DIR", str(cache))
        rep = init_robot(example_robot_data_dir() / "pr2_description/urdf/pr2.urdf", cache.parent / "robot")
        return get_robot(rep.path), cache


@pytest.fixture
def urdf_error(tmp_path) -> Callable[[str, str], tuple[Path, str]]:
    """``urdf_error(name, text)``: write ``text`` to ``tmp_path / name``, read it as a URDF
    tree and return (path, the error's text); fails the test if it reads without error."""
    from laban.backends.robots.urdf_tree import read_tree
    from laban.lang.errors import LabanError

    def read(name: str, text: str) -> tuple[Path, str]:
        f = tmp_path / name
        f.write_text(text)
        with pytest.raises(LabanError) as e:
            read_tree(f)
        return f, str(e.value)

    return read
