# The ranges of the robustness map (docs/uncertainty.md):
#   plant_node sweep --uncertainty docs/uncertainty.yaml --draws 60 --seed 1
# Each key is drawn uniformly from [low, high] for every draw; a key left out
# is not drawn (the nominal value). The controller keeps the nominal vehicle.
mass_scale: [0.9, 1.1]            # mass ±10 %
inertia_scale: [0.85, 1.15]       # I11, I22, I33 ±15 %, each on its own
thrust_scale: [0.95, 1.05]        # thrust (and moment) ±5 %, each motor on its own
cog_offset: [0.0, 0.01]           # centre of mass within 1 cm of the centre, any direction (m)
drag_scale: [0.5, 2.0]            # every drag coefficient 0.5–2×
motor_time_constant: [0.02, 0.04] # motor lag 20–40 ms (s)
state_delay: [0.0, 0.005]         # the state 0–5 ms late (s, whole steps)
wind_speed: [0.0, 5.0]            # horizontal wind 0–5 m/s, any direction
turbulence: today                 # Dryden with W20 = the drawn wind (a seed per draw)
