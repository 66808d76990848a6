string phase
float64 seconds
