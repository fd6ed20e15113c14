# The suite in three containers of one image on a shared network: simulator, stability analysis and
# MCAP recorder. From the repository root:
#   docker compose -f docker/compose.yaml up --build
# Paths here are relative to this folder: the build context is the repository root, the recordings
# land in docker/bags/. tests/test_docker.py checks this file against the repository.
name: tethersim

x-ros: &ros
  image: tethersim
  build:
    context: ..
    dockerfile: docker/Dockerfile
  environment:
    ROS_DOMAIN_ID: ${ROS_DOMAIN_ID:-42}
    ROS_AUTOMATIC_DISCOVERY_RANGE: SUBNET
  networks:
    - ros

services:
  sim:
    <<: *ros
    command: ["ros2", "run", "tether_sim", "sim"]

  analysis:
    <<: *ros
    command: ["ros2", "run", "tether_analysis", "analysis"]
    depends_on:
      - sim

  recorder:
    <<: *ros
    command: ["ros2", "run", "tether_sim", "record", "--ros-args", "-p", "out_dir:=/bags"]
    volumes:
      - ./bags:/bags
    depends_on:
      - sim
    # time to close the MCAP file after SIGINT
    stop_grace_period: 30s

networks:
  ros: {}
