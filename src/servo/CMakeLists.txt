# The servo link (edge module): ICS 3.5 / RCB-4 codecs, termios serial port, the two buses,
# and the simulated board on a pseudo-terminal (which runs a thread).
add_mealassist_library(NAME servo
  SOURCES protocol.cpp ics.cpp rcb4.cpp serial_port.cpp servo_bus.cpp ics_bus.cpp rcb4_bus.cpp
          sim_device.cpp sim_board.cpp
  DEPS mealassist::common Threads::Threads)
