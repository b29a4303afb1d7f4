# Motors that have completely failed and stopped (Definitions 7, 8 of the thesis).
# Motor numbers are 1-based, as in the thesis. An empty list restores every motor.
uint8[] failed_motors
# Partial faults (beyond the thesis; docs/partial_faults.md), each motor in one kind only:
# motors that give effectiveness[i] (in (0, 1)) of their thrust and rotor moment, and
# motors stuck at stuck_rpm[i] (rpm, > 0) whatever they are commanded. Same lengths pairwise;
# empty = none.
uint8[] degraded_motors
float64[] effectiveness
uint8[] stuck_motors
float64[] stuck_rpm
