# Robustness to the initial offset of AUV-S (docs/campaigns.md): the nominal (paper's) calm sea,
# 1,000 random initial poses of AUV-S around AUV-M's (2, 2, 2) m start, every controller.
# auv-sync campaign config/campaigns/offsets.yaml --out campaign_offsets
scenario: nominal
duration: 200
controllers: [osm_adp, adp, osm_adp_sampled, pid, smc]
seed: 7
samples: 1000
vary:
  slave.eta0[0]: {uniform: [-1.0, 3.0]}
  slave.eta0[1]: {uniform: [-1.0, 3.0]}
  slave.eta0[2]: {uniform: [-1.0, 3.0]}
  slave.eta0[4]: {uniform: [-0.3, 0.3]}
