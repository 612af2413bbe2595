"""Which Ray cluster a job joins (affexp.cluster): Ray's own conventions."""

from __future__ import annotations

import pytest

from affexp.cluster import ClusterLost, ClusterWatch, resolve_address


@pytest.mark.parametrize(("configured", "env", "expected"), [
    (None, None, None),                                  # a local instance of collect.workers CPUs
    (None, "127.0.0.1:6390", "127.0.0.1:6390"),         # RAY_ADDRESS, as `ray` itself reads it
    ("", "auto", "auto"),
    ("ray://head:10001", "127.0.0.1:6390", "ray://head:10001"),  # the config wins over the environment
    ("local", "127.0.0.1:6390", None),                   # forces a local instance
])
def test_the_address_follows_ray_s_convention(configured, env, expected, monkeypatch) -> None:
    if env is None:
        monkeypatch.delenv("RAY_ADDRESS", raising=False)
    else:
        monkeypatch.setenv("RAY_ADDRESS", env)
    assert resolve_address(configured) == expected


def test_a_head_that_stops_answering_is_a_lost_cluster_after_the_grace_period() -> None:
    import socket

    with socket.socket() as s:  # a port nothing listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    watch = ClusterWatch("127.0.0.1:%d" % port, ("127.0.0.1", port), lost_after=0.0)
    watch.check()  # the first silence starts the clock
    with pytest.raises(ClusterLost, match=rf"lost the Ray cluster at 127.0.0.1:{port} \(no answer for 0 s\)"):
        watch.check()
