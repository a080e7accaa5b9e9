# The harsh scenario (current, sea state 4, noise, thruster lag, model mismatch, acoustic link;
# docs/scenarios.md) over 1,000 random initial offsets and current directions; each run also gets
# its own sea seed (waves, noise, link losses), drawn from the campaign seed.
# auv-sync campaign config/campaigns/harsh.yaml --out campaign_harsh
scenario: harsh
duration: 200
controllers: [osm_adp, adp, osm_adp_sampled, pid, smc]
seed: 11
samples: 1000
vary:
  slave.eta0[0]: {uniform: [-1.0, 3.0]}
  slave.eta0[1]: {uniform: [-1.0, 3.0]}
  slave.eta0[2]: {uniform: [-1.0, 3.0]}
  current.direction: {uniform: [-3.141592653589793, 3.141592653589793]}
