# Two-layered-global (Fig. 2a): pi_hi observes every robot and object and picks an object id among M. Its
# networks' sizes depend on N and M: it runs only on scenarios with the N and M it was trained on.
name: two_layer_global
allocation: global
communicate: false
k_phi: 0.1             # unused
partner_target: false  # o_lo + 1 feature: nearest robot pursues the same l* (not in the paper; docs/method.md)
hi_interval: 1         # control steps per pi_hi decision, its action held in between (not in the paper; docs/method.md)
weight_evidence: false # o_hi's object-slot features; the global observation has none (docs/method.md)
observe_priority: false # eq 5's priorities in o_hi; the global pick keeps none (docs/method.md)
lo_critic_target: false # pi_lo's critic + l*'s row of the global state (not in the paper; docs/method.md)
