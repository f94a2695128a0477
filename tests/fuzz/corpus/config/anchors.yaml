algorithms:
  classical:
    tilt_scale: &a [0.5, 0.5]
  adaptive: {tilt_scale: *a}
? [x]
: 1
