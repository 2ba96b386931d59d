# A launcher campaign for calibration: three configurations of Fig. 9, 24 commanded
# conditions each (8 normal x 3 tangential velocities spanning both boundaries of the
# envelope), 20 trials per condition: 1440 trials.
#   build/bin/perch synth --design client/examples/calibration-design.yaml \
#       --effect pad_slip.max_travel=0.004 --seed 1 --out trials.csv
#   build/bin/perch calibrate --measured trials.csv --out calibration/
name: calibration-design
trials_per_condition: 20
# The launcher's scatter about the commanded conditions (1 sigma); calibrate assumes the
# same by default (--scatter 0.05 0.05 2).
scatter: {normal_velocity: 0.05, tangential_velocity: 0.05, pitch: 2.0}
lapse: 0.01           # 1% of trials fail for reasons outside the model (unknown_failure)
sensor_noise: 0.05    # N, force sensor noise before the 100 Hz filter (traces only)
configurations:
  - name: vertical
    normal_velocity: {min: 0.5, max: 3.3, count: 8}   # m/s: no_latch .. pad_failure
    tangential_velocity: {values: [0.0, 0.4, 0.8]}    # m/s
  - name: vertical-20deg
    normal_velocity: {min: 0.5, max: 3.3, count: 8}
    tangential_velocity: {values: [0.0, 0.4, 0.8]}
  - name: inverted                                    # the ceiling: a narrower envelope
    normal_velocity: {min: 0.4, max: 2.5, count: 8}
    tangential_velocity: {values: [0.0, 0.4, 0.8]}
