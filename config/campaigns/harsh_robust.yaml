# What each part of osm_adp_robust buys (docs/robust-at-sea.md): the variant, its five ablations
# (one part off each), the paper's osm_adp and the smoothest baseline (smc), on the first 200 runs of
# config/campaigns/harsh.yaml (same seed and draws: the runs of harsh_ablation_*.yaml too).
# auv-sync campaign config/campaigns/harsh_robust.yaml --out campaign_harsh_robust
scenario: harsh
duration: 200
controllers: [osm_adp_robust, osm_adp_robust_no_dob, osm_adp_robust_no_filter, osm_adp_robust_no_gain_cap,
              osm_adp_robust_no_pitch, osm_adp_robust_no_widen, osm_adp, smc]
seed: 11
samples: 200
vary:
  slave.eta0[0]: {uniform: [-1.0, 3.0]}
  slave.eta0[1]: {uniform: [-1.0, 3.0]}
  slave.eta0[2]: {uniform: [-1.0, 3.0]}
  current.direction: {uniform: [-3.141592653589793, 3.141592653589793]}
