# Ablation of the harsh campaign (docs/robust-at-sea.md): no model mismatch (the controller's models are the plants').
# The first 200 runs of config/campaigns/harsh.yaml (same seed, same draws: sample j is the same
# offset, current direction and sea seed in every harsh_ablation_*.yaml), one sea ingredient off.
# auv-sync campaign config/campaigns/harsh_ablation_no_mismatch.yaml --out campaign_ablation_no_mismatch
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
  mismatch.slave.inertia: [1.0, 1.0, 1.0, 1.0, 1.0]
  mismatch.slave.damping: [1.0, 1.0, 1.0, 1.0, 1.0]
  mismatch.slave.bg: 1.0
  mismatch.master.inertia: [1.0, 1.0, 1.0, 1.0, 1.0]
  mismatch.master.damping: [1.0, 1.0, 1.0, 1.0, 1.0]
  mismatch.master.bg: 1.0
