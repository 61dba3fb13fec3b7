"""NoSignalJunctionCrossingRoute (LB1.0 Scenario10): nothing is scripted."""

from tests.envs.scenarios.scenario_worlds import collisions, drive, scenario_env


def test_no_actor_and_no_rule_change():
    env = scenario_env([{"name": "Scenario10", "at": 5.0}], control="priority")
    sc = env.world.scenarios.scenarios[0]
    seen = []
    events = drive(
        env,
        until=lambda e: e.criteria.route_completion_m > 90.0,
        on_step=lambda e: seen.append(
            len(e.world.traffic.vehicles) + len(e.world.pedestrians.peds) + len(e.world.obstacles)
        ),
    )
    assert sc.triggered and sc.done
    assert max(seen) == 0 and collisions(events) == []
