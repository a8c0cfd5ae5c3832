# TIHDP with communication (paper Sec. IV): pi_hi outputs K priority commands c and the request/response bits
# alpha, beta; the dynamic task-priority layer (eqs 2-6) turns them into the target l*.
# Fields and their defaults: tihdp/config/schema.py (MethodConfig: allocation priority, communicate true, k_phi 0.1
# of Table II); this file and the others state only how a method differs from them.
name: tihdp
signal_init_p: 0.1     # p(alpha = 1), p(beta = 1) of the untrained pi_hi: rare signals at the start (docs/method.md)
nearest_init_p: 0.8    # p(c = +1) for the nearest object, 1 - p for the others: the untrained pi_hi keeps its target
