// replaced by the calibration sources
