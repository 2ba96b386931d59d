# A smaller launcher campaign: two configurations, 12 conditions each (6 normal x 2
# tangential velocities across both boundaries), 10 trials per condition: 240 trials.
# The calibration study's second design (bench/calibration_study.py --design small).
name: calibration-design-small
trials_per_condition: 10
scatter: {normal_velocity: 0.05, tangential_velocity: 0.05, pitch: 2.0}
lapse: 0.01
sensor_noise: 0.05
configurations:
  - name: vertical
    normal_velocity: {min: 0.5, max: 3.3, count: 6}
    tangential_velocity: {values: [0.0, 0.6]}
  - name: inverted
    normal_velocity: {min: 0.4, max: 2.5, count: 6}
    tangential_velocity: {values: [0.0, 0.6]}
