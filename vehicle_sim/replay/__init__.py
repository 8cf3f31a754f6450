"""`vehicle-sim replay`: run the navigation filter on real PX4 / ArduPilot flight logs.

`formats.read_log` turns a ULog or DataFlash file into a `logdata.LogData`
(samples in the estimator's types plus the autopilot's own estimate); the
replay runs an estimator over the samples, and the metrics compare its history
with the onboard estimate. Each external library has one module here: pyulog
in `ulog`, DFReader in `dataflash`, matplotlib in `plots`.
"""
