# osm_adp_robust on all 1,000 runs of config/campaigns/harsh.yaml (same seed, same draws: run i is
# run i of harsh.yaml, whose other controllers were measured on main; docs/robust-at-sea.md §4).
# auv-sync campaign config/campaigns/harsh_robust_1000.yaml --out campaign_harsh_robust_1000
scenario: harsh
duration: 200
controllers: [osm_adp_robust]
seed: 11
samples: 1000
vary:
  slave.eta0[0]: {uniform: [-1.0, 3.0]}
  slave.eta0[1]: {uniform: [-1.0, 3.0]}
  slave.eta0[2]: {uniform: [-1.0, 3.0]}
  current.direction: {uniform: [-3.141592653589793, 3.141592653589793]}
