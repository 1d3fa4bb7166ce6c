# The two processes of a flight as two services on one network: the fake vehicle streams
# MAVLink to the companion exactly as ArduPilot SITL or MAVProxy's --out would.
#   docker compose -f docker/compose.yaml up --build
# The companion's tlog lands in docker/logs/.
services:
  plant-bridge:
    build:
      context: ..
      dockerfile: docker/Dockerfile
    image: irmrac-companion
    command: >
      plant-bridge --aircraft c172p --airspeed-mps 50 --altitude-m 1000
      --out udpout:companion:14550 --clock realtime --armed
      --scenario /app/scenarios/default.toml
      --duration-s 240
    depends_on:
      - companion

  companion:
    image: irmrac-companion
    build:
      context: ..
      dockerfile: docker/Dockerfile
    command: >
      companion --connect udpin:0.0.0.0:14550 --controller c172p
      --schedule /app/scenarios/default.toml --engage-now
      --tlog /logs/flight.tlog
    volumes:
      - ./logs:/logs
    expose:
      - "14550/udp"

# Flying against ArduPilot SITL instead of the fake vehicle: drop the plant-bridge service
# and point SITL's MAVLink output at the companion. ArduPilot's SITL listens for a ground
# station on TCP 5760 (SERIAL0) and can stream to UDP with --out (or MAVProxy --out):
#
#  sitl:
#    image: <an ArduPilot SITL image>          # e.g. one built from ArduPilot's Dockerfile
#    command: >
#      sim_vehicle.py -v ArduPlane -f plane --no-rebuild --no-mavproxy
#      -A "--serial0=tcp:0" --out udpout:companion:14550
#    ports:
#      - "5760:5760"                             # a GCS may connect too
#
#  companion:
#    command: companion --connect udpin:0.0.0.0:14550 --controller c172p --tlog /logs/sitl.tlog
#
# On the vehicle set SYSID_MYGCS to the companion's --sysid (255 by default), RC_OVERRIDE_TIME
# (3 s default), and switch to MANUAL to engage; the companion checks these at connect.
