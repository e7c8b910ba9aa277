"""Ray backend: a tiny campaign on a local Ray instance gives the same rows as local runs.

Skipped only when Ray is missing or a local instance cannot start on this machine.
"""

from __future__ import annotations

import pytest

from spibot.experiments.campaign import TIMING_FIELDS, CampaignError, load_suite, run_campaign

ray = pytest.importorskip("ray")

# The fake mission lives in test_campaign (same folder, on the driver's sys.path, which the
# Ray backend passes to its workers).
from test_campaign import FAKE  # noqa: E402


def _strip(rows):
    return [{k: v for k, v in r.items() if k not in TIMING_FIELDS} for r in rows]


def test_ray_local_instance_matches_local_backend():
    suite = load_suite("smoke")
    try:
        on_ray = run_campaign(
            suite, ["affordance", "fsm"], 3, seed_base=7, backend="ray", workers=2, mission_fn=FAKE
        )
    except CampaignError:
        raise
    except Exception as error:  # Ray could not start here (no shared memory, ports...)
        if type(error).__module__.startswith("ray"):
            pytest.skip(f"local Ray instance could not start: {error}")
        raise
    local = run_campaign(suite, ["affordance", "fsm"], 3, seed_base=7, mission_fn=FAKE)
    assert _strip(on_ray.rows) == _strip(local.rows)
    assert {k: v for k, v in on_ray.summary.items() if k != "timing"} == {
        k: v for k, v in local.summary.items() if k != "timing"
    }
    assert on_ray.summary["timing"]["backend"] == "ray"
    assert not ray.is_initialized()  # the backend shut down the instance it started
