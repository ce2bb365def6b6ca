# device/sensor/: the sample sources (simulator, IIO, replay), their checks and pacing, the per-sample
# pipeline (calibration, angles, filter) and the tilt alarm.
inclino_library(inclino_device_sensor inclino_device_config inclino_calib inclino_sim)
