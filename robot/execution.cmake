# Sources of execution (SECs, action library, FSM, DMPs, arm backends; part of
# roar::robot) and its roar-robot commands.
set(ROAR_ROBOT_EXECUTION_SOURCES
)
set(ROAR_ROBOT_EXECUTION_CLI_SOURCES
)
