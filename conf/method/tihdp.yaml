# TIHDP with communication (paper Sec. IV): pi_hi outputs K priority commands c and the request/response bits
# alpha, beta; the dynamic task-priority layer (eqs 2-6) turns them into the target l*.
name: tihdp
allocation: priority   # priority | local | global
communicate: true      # request/response signals of eqs 2-3
k_phi: 0.1             # Table II
signal_init_p: 0.1     # p(alpha = 1), p(beta = 1) of the untrained pi_hi (0.5: no bias; docs/method.md)
partner_target: false  # o_lo + 1 feature: nearest robot pursues the same l* (not in the paper; docs/method.md)
hi_interval: 1         # control steps per pi_hi decision, its action held in between (not in the paper; docs/method.md)
weight_evidence: false # o_hi + 2 features per object slot: steps still under 1 / 2+ robots (not in the paper; docs/method.md)
evidence_contact: 0.45 # m, centre distance at which a robot touches a disc (weight evidence only)
evidence_still_speed: 0.02  # m/s, a disc slower than this stands still (weight evidence only)
evidence_steps: 20     # counts are divided by this and capped at 1 (weight evidence only)
observe_priority: false # o_hi + 2 features per object slot: robot i's priority of the disc, 1 if it is l* (not in the paper; docs/method.md)
lo_critic_target: false # pi_lo's critic + l*'s row of the global state (not in the paper; docs/method.md)
