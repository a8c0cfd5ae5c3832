# Scenario beyond_4L2M1H_6R: beyond the paper, more robots and objects than any Table III row (6 robots; 4 light, 2 medium, 1 heavy)
# Fields and allowed values: tihdp/config/task_schema.py (TaskConfig). Units: m, kg, control steps (10 Hz).
name: beyond_4L2M1H_6R  # used in run directories and reports
num_robots: 6           # N, TurtleBot3 Waffle Pi robots
objects:                 # disc objects per weight class (ids: light first, then medium, then heavy)
  light: 4              # one robot moves it
  medium: 2             # needs two robots
  heavy: 1              # no team moves it
mass:                    # kg per class, calibrated against the robots' traction (docs/physics.md)
  light: 1.0
  medium: 7.0
  heavy: 40.0
goal_radius: 0.1         # D: an object is delivered while within D of its goal (Table I)
episode_length: 400      # control steps per episode (Table I: 400)
layout:                  # reset layout, paper Sec. V-C / Fig. 4b
  robot_circle: 1.0      # robots' reference points lie on this circle ...
  robot_spread: 0.5      # ... and each robot starts uniformly within this distance of its point
  object_circle: 2.0     # objects' reference points
  object_spread: 0.3
  goal_circle: 3.0       # goals lie on this circle, at the angle of their object's reference point
num_nearest_objects: 3  # K, untransported objects in a robot's local view
num_nearest_robots: 2   # J, other robots in a robot's local view
