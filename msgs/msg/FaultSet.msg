# Motors that have completely failed and stopped (Definitions 7, 8 of the thesis).
# Motor numbers are 1-based, as in the thesis. An empty list restores every motor.
uint8[] failed_motors
