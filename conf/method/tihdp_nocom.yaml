# TIHDP without communication (Table III, "w/o com"): the priority layer without the request/response term.
name: tihdp_nocom
allocation: priority
communicate: false
k_phi: 0.1
partner_target: false  # o_lo + 1 feature: nearest robot pursues the same l* (not in the paper; docs/method.md)
hi_interval: 1         # control steps per pi_hi decision, its action held in between (not in the paper; docs/method.md)
