# TIHDP without communication (Table III, "w/o com"): the priority layer without the request/response term.
name: tihdp_nocom
allocation: priority
communicate: false
k_phi: 0.1
partner_target: false  # o_lo + 1 feature: nearest robot pursues the same l* (not in the paper; docs/method.md)
hi_interval: 1         # control steps per pi_hi decision, its action held in between (not in the paper; docs/method.md)
weight_evidence: false # o_hi + 2 features per object slot: steps still under 1 / 2+ robots (not in the paper; docs/method.md)
evidence_contact: 0.45 # m, centre distance at which a robot touches a disc (weight evidence only)
evidence_still_speed: 0.02  # m/s, a disc slower than this stands still (weight evidence only)
evidence_steps: 20     # counts are divided by this and capped at 1 (weight evidence only)
observe_priority: false # o_hi + 2 features per object slot: robot i's priority of the disc, 1 if it is l* (not in the paper; docs/method.md)
lo_critic_target: false # pi_lo's critic + l*'s row of the global state (not in the paper; docs/method.md)
