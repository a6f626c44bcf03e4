"""A deployment's certificate authority and per-principal certificates, for mutual TLS.

Pure: functions take keys, names and a time and return PEM bytes; writing them is the CLI's job
(``swarm certs``). Each principal (``robot-r1``, ``router-room1``, ...) gets a certificate whose
common name is its principal name, which the routers' access-control rules match
(``cert_common_names``). Every certificate is usable both as a TLS server and a client (routers
listen and connect with the same one); a router's also names, as subject alternative names, the
addresses clients dial, so that rustls's name check passes.

Keys are ECDSA P-256 (fast to make, accepted by rustls), in PKCS#8 PEM.
"""

from __future__ import annotations

import datetime as dt
import ipaddress
from dataclasses import dataclass

from cryptography import x509
from cryptography.hazmat.primitives import hashes, serialization
from cryptography.hazmat.primitives.asymmetric import ec
from cryptography.x509.oid import ExtendedKeyUsageOID, NameOID

from swarm.deploy.model import Deployment, Device, Observer, principal


@dataclass(frozen=True)
class Issued:
    """A private key and its certificate, both PEM."""

    key_pem: bytes
    cert_pem: bytes


def _key_pem(key: ec.EllipticCurvePrivateKey) -> bytes:
    return key.private_bytes(serialization.Encoding.PEM, serialization.PrivateFormat.PKCS8,
                             serialization.NoEncryption())


def _name(common_name: str, org: str) -> x509.Name:
    return x509.Name([x509.NameAttribute(NameOID.ORGANIZATION_NAME, org),
                      x509.NameAttribute(NameOID.COMMON_NAME, common_name)])


def make_ca(name: str, *, now: dt.datetime, days: int = 3650) -> Issued:
    """A self-signed certificate authority named ``name``."""
    key = ec.generate_private_key(ec.SECP256R1())
    subject = _name(name, "swarm deployment")
    cert = (
        x509.CertificateBuilder().subject_name(subject).issuer_name(subject).public_key(key.public_key())
        .serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5)).not_valid_after(now + dt.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=True, path_length=0), critical=True)
        .add_extension(x509.KeyUsage(digital_signature=True, key_cert_sign=True, crl_sign=True,
                                     content_commitment=False, key_encipherment=False, data_encipherment=False,
                                     key_agreement=False, encipher_only=False, decipher_only=False), critical=True)
        .add_extension(x509.SubjectKeyIdentifier.from_public_key(key.public_key()), critical=False)
        .sign(key, hashes.SHA256())
    )
    return Issued(_key_pem(key), cert.public_bytes(serialization.Encoding.PEM))


def _san(names: list[str]) -> list[x509.GeneralName]:
    out: list[x509.GeneralName] = []
    for n in dict.fromkeys(names):  # keep order, drop repeats
        try:
            out.append(x509.IPAddress(ipaddress.ip_address(n.strip("[]"))))
        except ValueError:
            out.append(x509.DNSName(n))
    return out


def issue(ca: Issued, common_name: str, *, names: list[str], now: dt.datetime, days: int = 825) -> Issued:
    """A certificate for ``common_name``, signed by ``ca``, valid for ``names`` (DNS names or IPs)."""
    ca_key = serialization.load_pem_private_key(ca.key_pem, password=None)
    ca_cert = x509.load_pem_x509_certificate(ca.cert_pem)
    if not isinstance(ca_key, ec.EllipticCurvePrivateKey):
        raise ValueError("the CA key must be an EC key (made by swarm certs)")
    key = ec.generate_private_key(ec.SECP256R1())
    cert = (
        x509.CertificateBuilder().subject_name(_name(common_name, "swarm deployment"))
        .issuer_name(ca_cert.subject).public_key(key.public_key()).serial_number(x509.random_serial_number())
        .not_valid_before(now - dt.timedelta(minutes=5)).not_valid_after(now + dt.timedelta(days=days))
        .add_extension(x509.BasicConstraints(ca=False, path_length=None), critical=True)
        .add_extension(x509.KeyUsage(digital_signature=True, key_encipherment=False, key_cert_sign=False,
                                     crl_sign=False, content_commitment=False, data_encipherment=False,
                                     key_agreement=False, encipher_only=False, decipher_only=False), critical=True)
        .add_extension(x509.ExtendedKeyUsage([ExtendedKeyUsageOID.SERVER_AUTH, ExtendedKeyUsageOID.CLIENT_AUTH]),
                       critical=False)
        .add_extension(x509.SubjectAlternativeName(_san([common_name, *names])), critical=False)
        .add_extension(x509.AuthorityKeyIdentifier.from_issuer_public_key(ca_key.public_key()), critical=False)
        .sign(ca_key, hashes.SHA256())
    )
    return Issued(_key_pem(key), cert.public_bytes(serialization.Encoding.PEM))


def router_names(dep: Deployment, router_id: str) -> list[str]:
    """The addresses clients and other routers dial to reach ``router_id`` (for its certificate)."""
    router = dep.router(router_id)
    names = [dep.host(router.host).address]
    names += [e.host for e in router.listen if not e.wildcard]
    return names


def deployment_certs(dep: Deployment, ca: Issued, *, now: dt.datetime, days: int = 825) -> dict[str, Issued]:
    """principal name -> its certificate, for every principal of ``dep``."""
    out = {principal("router", r.id): issue(ca, principal("router", r.id), names=router_names(dep, r.id),
                                            now=now, days=days) for r in dep.routers}
    for role, device in dep.devices():
        name = principal(role, device.id)
        out[name] = issue(ca, name, names=page_names(dep, device) if role == "observer" else [], now=now, days=days)
    return out


def page_names(dep: Deployment, device: Device) -> list[str]:
    """What a browser dials to reach an observer's page (its host's address, the page's own host
    unless a wildcard): the names its certificate must carry for HTTPS."""
    http = device.http if isinstance(device, Observer) else None
    if not http:
        return []
    host = http.rsplit(":", 1)[0]
    return [dep.host(device.host).address] + ([] if host in ("0.0.0.0", "::", "[::]") else [host])


def common_name(cert_pem: bytes) -> str:
    """The subject common name of a PEM certificate."""
    attrs = x509.load_pem_x509_certificate(cert_pem).subject.get_attributes_for_oid(NameOID.COMMON_NAME)
    return str(attrs[0].value) if attrs else ""
