# A 2-D gain sweep of OSM-ADP (k1 x mu), each grid point over the same 20 random initial offsets
# (common random numbers): heat maps of the success rate and of the median peak force.
# auv-sync campaign config/campaigns/gains.yaml --out campaign_gains
scenario: nominal
duration: 200
controllers: [osm_adp]
seed: 3
samples: 20
heatmap: peak_force_N
vary:
  osm_adp.k1: {values: [0.25, 0.5, 1.0, 2.0]}
  osm_adp.mu: {linspace: [0.25, 1.0, 4]}
  slave.eta0[0]: {uniform: [-1.0, 3.0]}
  slave.eta0[1]: {uniform: [-1.0, 3.0]}
