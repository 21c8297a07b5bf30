# The shipped student planner: the policy, its companion, the shared selection (docs/planners.md).
name: primer
