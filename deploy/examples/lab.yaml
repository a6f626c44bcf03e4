# An example lab: two rooms, a zenoh router each, linked; robots are clients of their room's router.
# Runs on one machine (every address 127.0.0.1, distinct ports), with simulated hardware:
#   swarm certs deploy/examples/lab.yaml --out deploy/examples/lab-certs
#   swarm up deploy/examples/lab.yaml --host room1      # in one terminal
#   swarm up deploy/examples/lab.yaml --host room2      # in another
# The schema is in docs/deployment.md.
prefix: swarm
security:
  mode: mtls              # off | password | mtls: one switch
  certs: lab-certs        # made by `swarm certs`; relative to this file
hosts:
  - {name: room1, address: 127.0.0.1}
  - {name: room2, address: 127.0.0.1}
routers:
  - {id: room1, host: room1, listen: [tls/127.0.0.1:7611]}
  - {id: room2, host: room2, listen: [tls/127.0.0.1:7612], links: [room1]}
sims:
  # the simulated world renders every robot's camera and turns its wheels, wherever the robot runs
  - {id: sim, host: room1, router: room1}
navigators:
  - {id: n1, host: room2, router: room2, beacon_id: b1, config: {beacon_pose: [1.5, 1.5, 0.5236], ceiling: 2.70}}
observers:
  - {id: o1, host: room1, router: room1, camera: sim, http: "127.0.0.1:8081", command: true}
robots:
  - {id: r1, host: room1, router: room1, camera: sim, serial: sim, motors: {v_max: 0.12}}
  - {id: r2, host: room1, router: room1, camera: sim, serial: sim}
  - {id: r3, host: room2, router: room2, camera: sim, serial: sim, mount: {yaw: 0.0}}
  - {id: r4, host: room2, router: room2, camera: sim, serial: sim, behaviour: wander}
operators:
  # `swarm send r1 stop --zenoh-config RENDERED/operator-op.json5`
  - {id: op, host: room1, router: room1}
