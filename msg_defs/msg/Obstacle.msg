# One obstacle: a vertical cylinder (eq. 9 uses the horizontal distance), in the world frame (ENU).
uint32 id
geometry_msgs/Point position     # m, its centre when the set is applied (z is not used)
geometry_msgs/Vector3 velocity   # m/s, constant over the horizon (z is not used; 0 = fixed)
float64 radius                   # m, >= 0: added to d_o,saf
