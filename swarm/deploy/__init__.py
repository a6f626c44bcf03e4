"""Deployments: the deployment file's schema, what it renders to on each host (zenoh configs,
access control, command lines), and the certificates and passwords its principals prove
themselves with. Pure modules; the CLI (swarm.cli.deploy, swarm.cli.certs, swarm.cli.up) does the I/O."""
