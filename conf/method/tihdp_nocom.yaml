# TIHDP without communication (Table III, "w/o com"): the priority layer without the request/response term.
name: tihdp_nocom
allocation: priority
communicate: false
k_phi: 0.1
