"""Where compiled kernels are cached."""

from __future__ import annotations

from pathlib import Path

from server.sim.kernels.jit import cache_dir


def test_kernels_cache_beside_their_modules_when_the_package_is_writable():
    assert cache_dir(True, {}) is None
    assert cache_dir(True, {"XDG_CACHE_HOME": "/x/cache"}) is None


def test_a_read_only_install_caches_in_the_users_cache_unless_told_otherwise():
    assert cache_dir(False, {"XDG_CACHE_HOME": "/x/cache"}) == "/x/cache/showlab/numba"
    assert cache_dir(False, {}) == str(Path.home() / ".cache" / "showlab" / "numba")
    assert cache_dir(False, {"NUMBA_CACHE_DIR": "/mine"}) is None  # numba reads the user's
