# Sources of the PDDL planner (part of roar::robot) and its roar-robot commands.
set(ROAR_ROBOT_PLANNING_SOURCES
)
set(ROAR_ROBOT_PLANNING_CLI_SOURCES
)
