# Stopping criteria for the convergence curves of bench/dpgo (split benchmark graphs): tighter
# than the paper's eps_g = 0.1, so that the curve of relative suboptimality continues below
# 1e-3 on graphs whose cost is small (parking-garage: f ~ 0.63, where a gradient of 0.1 is
# still 1e-3 away from the optimum).
gradient_tolerance: 0.001
function_tolerance: 1.0e-10
