"""The simulated world: a world file becomes a Layout, the engine runs it, aisd hosts it.

world file (.toml) -> world_schema -> layout_builder + seed -> Layout -> engine -> sim_world

World definition
  world_schema    the world file's TOML schema, its checks, loader and the built-in list
  floorplan       a bitmap floorplan (dark pixels) turned into wall segments, and its free space
  layout_builder  build_layout(world, seed): fixed parts as written, [random] drawn -> Layout
  placement       seeded placement of boxes and start poses, and its planar geometry
  placement_kernels  numba kernels of that geometry, bit for bit the numpy code's arithmetic
  start_check     start poses a robot can stand on, checked with the robot's radius
  layout          Layout: one world's segments, colours, heights, starts and task after its seed

Running
  sim_world       SimWorld: the world as one hosted driver (engine, lockstep, reset, ground truth)
  engine          physics at a fixed step, sensors once per control period, over all robots
  robot           one simulated robot: a robot description as a body plus its sensors
  body            a differential-drive body in pymunk: wheel speeds in, odometry out
  rangers         sonar and IR models, over raycast
  raycast         numba kernels casting every ray of one robot against the scene
  camera          the forward camera image and its blobfinder, rendered from the scene
  scene           what the sensors see: static segments and the robots' outlines

Serving
  driver          the ``sim`` entry point (pyproject.toml): SimDriver opens a SimWorld
  map_reply       the sim/req/map WorldMap reply, built from the current Layout
  emulator_backend  a simulated robot behind an emulated firmware (``aisd emulate``)
"""
