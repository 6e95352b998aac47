# A rig with a real load cell: Gaussian noise and a resolution step on the force reading.
# 0.5 N rms against ~1000 N peak forces: what a 25 kN cell reads at ~0.002 % of full scale.
# The actuator is ideal (the specimen sees the commanded position) and no limits are set.
load_cell: {noise_sigma: 0.5 N, resolution: 0.01 N}
