"""swarm certs' core: a CA, and per-principal certificates it signs with the right names and uses."""

from __future__ import annotations

import datetime as dt
import ipaddress

import pytest
from cryptography import x509
from cryptography.exceptions import InvalidSignature
from cryptography.x509.oid import ExtendedKeyUsageOID

from swarm.core.testing import ROOT
from swarm.deploy.certs import common_name, deployment_certs, make_ca
from swarm.deploy.schema import load_deployment

NOW = dt.datetime(2026, 1, 1, tzinfo=dt.timezone.utc)


def test_every_principal_gets_a_certificate_signed_by_the_ca() -> None:
    dep = load_deployment(ROOT / "deploy" / "examples" / "lab.yaml")
    ca = make_ca("test CA", now=NOW)
    issued = deployment_certs(dep, ca, now=NOW)
    assert sorted(issued) == sorted(dep.principals())
    ca_cert = x509.load_pem_x509_certificate(ca.cert_pem)
    assert ca_cert.extensions.get_extension_for_class(x509.BasicConstraints).value.ca
    for name, item in issued.items():
        cert = x509.load_pem_x509_certificate(item.cert_pem)
        cert.verify_directly_issued_by(ca_cert)
        assert common_name(item.cert_pem) == name
        eku = cert.extensions.get_extension_for_class(x509.ExtendedKeyUsage).value
        assert {ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH} <= set(eku)
        assert cert.not_valid_after_utc > NOW + dt.timedelta(days=800)
        assert item.key_pem.startswith(b"-----BEGIN PRIVATE KEY-----")
    san = x509.load_pem_x509_certificate(issued["router-room1"].cert_pem).extensions.get_extension_for_class(
        x509.SubjectAlternativeName).value
    assert ipaddress.ip_address("127.0.0.1") in san.get_values_for_type(x509.IPAddress)
    # the observer's page is reached at its host's address (HTTPS beyond loopback checks that name)
    page = x509.load_pem_x509_certificate(issued["observer-o1"].cert_pem).extensions.get_extension_for_class(
        x509.SubjectAlternativeName).value
    assert ipaddress.ip_address(dep.host("room1").address) in page.get_values_for_type(x509.IPAddress)


def test_another_ca_does_not_verify() -> None:
    """Even under our CA's very name, another CA's certificate fails on its signature."""
    dep = load_deployment(ROOT / "deploy" / "examples" / "lab.yaml")
    ours, impostor, other = make_ca("ours", now=NOW), make_ca("ours", now=NOW), make_ca("theirs", now=NOW)
    ours_cert = x509.load_pem_x509_certificate(ours.cert_pem)
    x509.load_pem_x509_certificate(deployment_certs(dep, ours, now=NOW)["robot-r1"].cert_pem
                                   ).verify_directly_issued_by(ours_cert)  # the control: ours verifies
    forged = x509.load_pem_x509_certificate(deployment_certs(dep, impostor, now=NOW)["robot-r1"].cert_pem)
    with pytest.raises(InvalidSignature):
        forged.verify_directly_issued_by(ours_cert)
    foreign = x509.load_pem_x509_certificate(deployment_certs(dep, other, now=NOW)["robot-r1"].cert_pem)
    with pytest.raises(ValueError, match="does not match certificate issuer"):
        foreign.verify_directly_issued_by(ours_cert)
