# TIHDP without communication (Table III, "w/o com"): the priority layer without the request/response term.
name: tihdp_nocom
communicate: false
nearest_init_p: 0.8    # as method=tihdp: the untrained pi_hi keeps its target (docs/method.md)
