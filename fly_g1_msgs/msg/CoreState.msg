# Summary of the recurrent core after one policy call (paper eq. 2).
std_msgs/Header header
uint32 step
# Class means of h' over the DN, IN and MN labelled entries.
string[] class_names
float32[] class_means
# Means of h' over the 37 visualisation groups.
string[] group_names
float32[] group_means
# Euclidean norm of the descending bottleneck z (eq. S-descending).
float32 z_norm
# Raw action a_t (15, policy action order).
float32[] action
# Full motor state h' (3609) when the policy node's publish_full_state parameter is true; else empty.
float32[] h
# Interventions in force for this call.
bool motor_state_reset
string substitution
