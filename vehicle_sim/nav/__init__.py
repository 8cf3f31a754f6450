"""The flight computer's navigation: the paper's SR-CDKF (and an EKF baseline) fusing IMU, mag, GPS, flow, baro.

Entry point: ``vehicle_sim.nav.estimator.Estimator`` (``handle(sample)``, ``solution()``,
``status()``); offline replay: ``vehicle_sim.nav.runner.run``.
"""
