"""`vehicle-sim replay`: run the navigation filter on real PX4 / ArduPilot flight logs.

Pipeline: `formats.read_log` detects the format by magic bytes and hands the
file to `ulog` (pyulog) or `dataflash` (pymavlink's DFReader); both convert
columns to the estimator's sample types through `build` and return a
`logdata.LogData`. `tuning.tune` picks the filter's configuration (the noise
profile of ``nav.profile`` and the autopilot's own figures), `run.replay` drives
``nav.estimator.Estimator`` over the samples, `baseline.madgwick` runs a MARG
filter on the same samples, `metrics.compare` scores each history against the
log's onboard estimate, and `report` / `plots` write the CSV, JSON, table and
figures. `command` is the CLI and `bench` the ``replay_realtime_factor``
provider. Each external library has one module here: pyulog in `ulog`, DFReader
in `dataflash`, ahrs in `baseline`, matplotlib in `plots`.
"""
