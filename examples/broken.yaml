# A scene with a mistake, to see how slsim reports one:
#   slsim design examples/broken.yaml
# prints one line naming this file, the field and the problem, and exits 2.
extends: ../scenes/bumper_night_1p2m.yaml
projectors:
  - name: laser
    power_w: -0.05
