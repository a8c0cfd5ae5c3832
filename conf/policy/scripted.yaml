# Non-learned pusher (tihdp/control/scripted.py): each robot goes behind its nearest untransported object
# and pushes it along the object->goal line. Fields: tihdp/config/schema.py (ScriptedPolicyConfig).
name: scripted
standoff: 0.12           # m behind the disc's rim where the robot lines up before pushing
align_tolerance: 0.35    # rad, heading error below which the robot drives forward
lateral_tolerance: 0.08  # m off the push line above which the robot backs off and re-approaches
