"""``scripts/rule_opportunities.py``: rule encounters counted from route geometry and completion."""

import json
from pathlib import Path

from tests.scripts.script_module import ROOT, load_script

EXPERT = ROOT / "results" / "reference" / "expert" / "town05-long-like" / "results.json"


def _script():
    return load_script("rule_opportunities")


def test_a_completed_route_reaches_every_junction_and_a_stopped_one_none(tmp_path: Path) -> None:
    script = _script()
    data = json.loads(EXPERT.read_text())
    full = script.count_encounters(EXPERT)
    assert full.runs == 30 and full.red_lights_run == 0 and full.stop_signs_run == 0
    # The expert completes every run, so it enters every junction of the suite, 3 seeds each.
    entries = {
        rec["route_id"]: script.junction_entries(rec["suite"], rec["route_id"])
        for rec in data["_checkpoint"]["records"]
    }
    assert full.signals_reached == 3 * sum(k == "signal" for e in entries.values() for _, k in e)
    assert full.stops_reached == 3 * sum(k == "stop" for e in entries.values() for _, k in e)
    assert full.signals_reached > 0 and full.stops_reached > 0
    # The same runs cut to 0 m reach nothing.
    for rec in data["_checkpoint"]["records"]:
        rec["route_completion_m"] = 0.0
    stopped = tmp_path / "results.json"
    stopped.write_text(json.dumps(data))
    none = script.count_encounters(stopped)
    assert (none.km, none.signals_reached, none.stops_reached) == (0.0, 0, 0)
