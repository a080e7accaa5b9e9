# Ablation of the harsh campaign (docs/robust-at-sea.md): no thruster lag.
# The first 200 runs of config/campaigns/harsh.yaml (same seed, same draws: sample j is the same
# offset, current direction and sea seed in every harsh_ablation_*.yaml), one sea ingredient off.
# auv-sync campaign config/campaigns/harsh_ablation_no_lag.yaml --out campaign_ablation_no_lag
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
  thruster_lag.time_constant: [0.0, 0.0, 0.0, 0.0, 0.0]
