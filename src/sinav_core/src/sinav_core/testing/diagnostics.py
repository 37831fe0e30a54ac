"""Read what nodes report on /diagnostics and whether they answer, for the reliability tests."""

from __future__ import annotations

import time
import xmlrpc.client
from typing import Any

from sinav_core.testing.roscore import RosCore

__all__ = ["answering_nodes", "latest_diagnostics"]


def latest_diagnostics(rospy: Any, names: list[str], timeout_s: float = 10.0) -> dict[str, Any]:
    """The newest DiagnosticStatus of each node in ``names`` (sinav nodes publish once a second),
    waiting up to ``timeout_s`` for all of them."""
    from diagnostic_msgs.msg import DiagnosticArray

    latest: dict[str, Any] = {}
    sub = rospy.Subscriber("/diagnostics", DiagnosticArray,
                           lambda m: latest.update({s.name: s for s in m.status}), queue_size=20)
    deadline = time.monotonic() + timeout_s
    while not set(names) <= set(latest) and time.monotonic() < deadline:
        time.sleep(0.1)
    sub.unregister()
    return latest


def answering_nodes(core: RosCore, names: list[str]) -> list[str]:
    """The nodes in ``names`` that answer their XML-RPC API (what ``rosnode ping`` does)."""
    master = xmlrpc.client.ServerProxy(core.uri)
    answering = []
    for name in names:
        code, _, uri = master.lookupNode("/sinav_test", name)
        if code != 1:
            continue
        try:
            if xmlrpc.client.ServerProxy(uri).getPid("/sinav_test")[0] == 1:
                answering.append(name)
        except OSError:
            pass
    return answering
