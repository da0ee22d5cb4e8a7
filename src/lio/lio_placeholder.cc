// replaced by the odometry sources
