# Which thruster of the paper_six layout fails, and when, under each allocation method
# (docs/thrusters.md): every thruster (0-5) dead from t = 25, 50 or 100 s, constrained against
# pinv + clamp, each over the same 2 random initial offsets of AUV-S (common random numbers).
# Thruster layouts run in the Python engine (simulate(); not compiled): 72 missions in 294 s on one
# worker of the 2-core machine (2026-12-18). Its table and figure: tools/thruster_failures_table.py.
# nice -n 5 auv-sync campaign config/campaigns/thruster_failures.yaml --out campaign_thruster_failures
scenario: nominal
duration: 150
controllers: [osm_adp]
seed: 21
samples: 2
set:
  thrusters.layout: paper_six
vary:
  thrusters.allocation: {values: [constrained, pinv]}
  thrusters.failures: {values: ["0@25:zero", "1@25:zero", "2@25:zero", "3@25:zero", "4@25:zero", "5@25:zero",
                                "0@50:zero", "1@50:zero", "2@50:zero", "3@50:zero", "4@50:zero", "5@50:zero",
                                "0@100:zero", "1@100:zero", "2@100:zero", "3@100:zero", "4@100:zero",
                                "5@100:zero"]}
  slave.eta0[0]: {uniform: [-0.5, 0.5]}
  slave.eta0[1]: {uniform: [-0.5, 0.5]}
