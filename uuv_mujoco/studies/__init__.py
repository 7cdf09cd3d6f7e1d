"""Studies built on missions and the vehicle: the step response, tuning, the benchmark."""
