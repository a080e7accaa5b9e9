# Navigation in the loop (docs/navigation.md): the navigation scenario (every sensor on both vehicles,
# each vehicle's EKF feeding the controller, calm sea) over 200 random initial offsets; each run also
# gets its own sea seed (every sensor's noise, dropouts and outliers), drawn from the campaign seed.
# Runs on the Python engine (the compiled core refuses navigation.mode: estimator; the campaign says
# so) with the filter's compiled kernels: 1,000 missions in 20-21 min on 2 workers (AUV-S's relative fix;
# 53-72 min with AUV-S's own USBL, whose fixes re-run 5x as many samples) (docs/navigation.md, "Campaign").
# auv-sync campaign config/campaigns/navigation.yaml --out campaign_navigation
scenario: navigation
duration: 200
controllers: [osm_adp, adp, osm_adp_sampled, pid, smc]
seed: 20
samples: 200
vary:
  slave.eta0[0]: {uniform: [-1.0, 3.0]}
  slave.eta0[1]: {uniform: [-1.0, 3.0]}
  slave.eta0[2]: {uniform: [-1.0, 3.0]}
