from vehicle_sim.bench.mavlink import measure


def test_bench_reports_endpoint_cpu_fraction_and_decode_rate():
    figures = measure()
    assert set(figures) == {"mavlink_cpu_fraction", "mavlink_decode_frames_per_s"}
    assert 0.0 < figures["mavlink_cpu_fraction"] < 0.5  # both links at default rates
    assert figures["mavlink_decode_frames_per_s"] > 1000.0
