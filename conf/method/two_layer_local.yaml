# Two-layered-local (Fig. 2b): pi_hi observes the K nearest objects / J nearest robots and picks one of the K.
name: two_layer_local
allocation: local
communicate: false
k_phi: 0.1             # unused
partner_target: false  # o_lo + 1 feature: nearest robot pursues the same l* (not in the paper; docs/method.md)
hi_interval: 1         # control steps per pi_hi decision, its action held in between (not in the paper; docs/method.md)
