# Ablation of the harsh campaign (docs/robust-at-sea.md): no odometry noise or bias (either vehicle).
# The first 200 runs of config/campaigns/harsh.yaml (same seed, same draws: sample j is the same
# offset, current direction and sea seed in every harsh_ablation_*.yaml), one sea ingredient off.
# auv-sync campaign config/campaigns/harsh_ablation_no_noise.yaml --out campaign_ablation_no_noise
scenario: harsh
duration: 200
controllers: [osm_adp, smc, osm_adp_robust]
seed: 11
samples: 200
vary:
  slave.eta0[0]: {uniform: [-1.0, 3.0]}
  slave.eta0[1]: {uniform: [-1.0, 3.0]}
  slave.eta0[2]: {uniform: [-1.0, 3.0]}
  current.direction: {uniform: [-3.141592653589793, 3.141592653589793]}
set:
  noise.slave.pose_std: [0.0, 0.0, 0.0, 0.0, 0.0]
  noise.slave.pose_bias: [0.0, 0.0, 0.0, 0.0, 0.0]
  noise.slave.twist_std: [0.0, 0.0, 0.0, 0.0, 0.0]
  noise.slave.twist_bias: [0.0, 0.0, 0.0, 0.0, 0.0]
  noise.master.pose_std: [0.0, 0.0, 0.0, 0.0, 0.0]
  noise.master.twist_std: [0.0, 0.0, 0.0, 0.0, 0.0]
