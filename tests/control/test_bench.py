from vehicle_sim.bench import control as bench


def test_control_cost_per_tick_is_measured_without_the_estimator():
    us = bench.control_us_per_tick(n_ticks=500)
    assert 0.0 < us < 1000.0
