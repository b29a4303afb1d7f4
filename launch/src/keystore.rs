//! `multirotor_launch security ...`: an SROS2 keystore without the `sros2`
//! CLI (docs/security.md). The layout is the one `ros2 security
//! create_keystore` / `create_enclave` make:
//!
//! ```text
//! DIR/public/{identity_ca,permissions_ca}.cert.pem
//! DIR/private/{identity_ca,permissions_ca}.key.pem
//! DIR/enclaves/governance.{xml,p7s}
//! DIR/enclaves/<enclave>/{cert.pem,key.pem,identity_ca.cert.pem,
//!     permissions_ca.cert.pem,governance.p7s,permissions.xml,permissions.p7s}
//! ```
//!
//! with the OpenSSL library through the `openssl` crate (the one RustDDS's
//! `security` feature links anyway): ECDSA P-256 keys (PKCS#8, unencrypted,
//! as SROS2's), SHA-256 X.509 v3 certificates, and the governance and
//! permissions signed by the permissions CA as S/MIME, PKCS#7 detached with
//! a text/plain header (`openssl smime -sign -text`, SROS2's
//! `PKCS7Options.DetachedSignature | Text`). SROS2 uses one CA for both
//! roles (two names, one key); here they are two CAs.
//!
//! Policies are in SROS2's policy format (`launch/policy/multirotor.policy.xml`,
//! the shipped one): per enclave, profiles with `<topics publish="ALLOW"
//! subscribe="ALLOW">` and `<services reply="ALLOW" request="ALLOW">`,
//! mapped to DDS names as rmw does: topic `/x` is `rt/x`, a service `/s` is
//! `rq/sRequest` and `rr/sReply`; every grant may also publish and
//! subscribe `ros_discovery_info`. `DENY` and actions are not supported.

use std::{
    fs,
    path::{Path, PathBuf},
};

use multirotor_ros::security::{check_enclave_name, enclave_dir};
use openssl::{
    asn1::{Asn1Integer, Asn1Time},
    bn::{BigNum, MsbOption},
    ec::{EcGroup, EcKey},
    error::ErrorStack,
    hash::MessageDigest,
    nid::Nid,
    pkcs7::{Pkcs7, Pkcs7Flags},
    pkey::{PKey, Private},
    stack::Stack,
    x509::{
        extension::{BasicConstraints, KeyUsage, SubjectKeyIdentifier},
        X509Name, X509NameBuilder, X509,
    },
};

/// The shipped policy: every enclave of the node set and `/operator`.
pub const SHIPPED_POLICY: &str = include_str!("../policy/multirotor.policy.xml");

/// How long certificates and grants are valid (days): SROS2's ten years.
pub const VALID_DAYS: u32 = 3650;

/// How long before its creation a certificate or a grant is valid (s): a
/// day, as SROS2 makes them, so that no peer takes a fresh one for a future
/// one (Fast DDS reads a grant's dates as local time, docs/security.md;
/// clocks of two hosts differ).
pub const BACKDATE_SECS: i64 = 86_400;

/// The domains the governance and the grants cover: every ROS domain id.
const MAX_DOMAIN: u16 = multirotor_ros::env::MAX_DOMAIN_ID;

/// What went wrong making a keystore.
#[derive(Debug, thiserror::Error)]
pub enum KeystoreError {
    /// Reading or writing a file.
    #[error("{}: {source}", .path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// OpenSSL refused.
    #[error("openssl: {0}")]
    Ssl(#[from] ErrorStack),
    /// A bad policy file or enclave name.
    #[error("{0}")]
    Policy(String),
}

type Result<T> = std::result::Result<T, KeystoreError>;

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> KeystoreError + '_ {
    move |source| KeystoreError::Io {
        path: path.to_path_buf(),
        source,
    }
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    if let Some(parent) = path.parent() {
        fs::create_dir_all(parent).map_err(io(parent))?;
    }
    fs::write(path, bytes).map_err(io(path))
}

fn write_private(path: &Path, bytes: &[u8]) -> Result<()> {
    write(path, bytes)?;
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        fs::set_permissions(path, fs::Permissions::from_mode(0o600)).map_err(io(path))?;
    }
    Ok(())
}

fn read(path: &Path) -> Result<Vec<u8>> {
    fs::read(path).map_err(io(path))
}

fn new_key() -> Result<PKey<Private>> {
    let group = EcGroup::from_curve_name(Nid::X9_62_PRIME256V1)?;
    Ok(PKey::from_ec_key(EcKey::generate(&group)?)?)
}

fn common_name(cn: &str) -> Result<X509Name> {
    let mut b = X509NameBuilder::new()?;
    b.append_entry_by_nid(Nid::COMMONNAME, cn)?;
    Ok(b.build())
}

fn serial() -> Result<Asn1Integer> {
    let mut bn = BigNum::new()?;
    bn.rand(127, MsbOption::MAYBE_ZERO, false)?;
    Ok(bn.to_asn1_integer()?)
}

/// A certificate's validity period when it is not the default, from now for
/// [`VALID_DAYS`]: for tests of expired and not yet valid certificates
/// (`--not-before` / `--not-after`, docs/security.md). Seconds since the
/// Unix epoch, UTC.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Validity {
    /// notBefore (default: now − [`BACKDATE_SECS`]).
    pub not_before: Option<i64>,
    /// notAfter (default: now + [`VALID_DAYS`]).
    pub not_after: Option<i64>,
}

impl Validity {
    /// From the command line's RFC 3339 times; notBefore must not be after
    /// notAfter.
    pub fn parse(not_before: Option<&str>, not_after: Option<&str>) -> Result<Validity> {
        let parse = |flag: &str, s: Option<&str>| {
            s.map(|s| {
                parse_rfc3339(s).ok_or_else(|| {
                    KeystoreError::Policy(format!(
                        "{flag} {s:?}: not an RFC 3339 time (YYYY-MM-DDThh:mm:ssZ or an offset such as +02:00)"
                    ))
                })
            })
            .transpose()
        };
        let v = Validity {
            not_before: parse("--not-before", not_before)?,
            not_after: parse("--not-after", not_after)?,
        };
        let now = unix_now();
        let (from, until) = (
            v.not_before.unwrap_or(now - BACKDATE_SECS),
            v.not_after.unwrap_or(now + i64::from(VALID_DAYS) * 86_400),
        );
        if from > until {
            return Err(KeystoreError::Policy(format!(
                "the certificate would end before it begins (notBefore {}, notAfter {})",
                rfc3339(from),
                rfc3339(until)
            )));
        }
        Ok(v)
    }
}

fn unix_now() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| d.as_secs() as i64)
        .unwrap_or(0)
}

/// Days since 1970-01-01 of a civil date (Howard Hinnant's days_from_civil).
fn days_from_civil(year: i64, month: i64, day: i64) -> i64 {
    let y = if month <= 2 { year - 1 } else { year };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let mp = (month + 9) % 12;
    let doy = (153 * mp + 2) / 5 + day - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    era * 146_097 + doe - 719_468
}

/// `YYYY-MM-DDThh:mm:ss` followed by `Z` or `±hh:mm` (RFC 3339 without
/// fractions of a second) as seconds since the epoch; `None` if it is not
/// one or names no real date.
pub fn parse_rfc3339(s: &str) -> Option<i64> {
    let b = s.as_bytes();
    if b.len() < 20 || !s.is_ascii() {
        return None;
    }
    let num = |r: std::ops::Range<usize>| -> Option<i64> {
        let t = &s[r];
        t.bytes()
            .all(|c| c.is_ascii_digit())
            .then(|| t.parse().ok())
            .flatten()
    };
    let sep = |i: usize, c: &[u8]| c.contains(&b[i]);
    if !(sep(4, b"-") && sep(7, b"-") && sep(10, b"Tt") && sep(13, b":") && sep(16, b":")) {
        return None;
    }
    let (year, month, day) = (num(0..4)?, num(5..7)?, num(8..10)?);
    let (hour, minute, second) = (num(11..13)?, num(14..16)?, num(17..19)?);
    let offset = match &s[19..] {
        "Z" | "z" => 0,
        o if o.len() == 6 && (o.starts_with('+') || o.starts_with('-')) && sep(22, b":") => {
            let (h, m) = (num(20..22)?, num(23..25)?);
            if h > 23 || m > 59 {
                return None;
            }
            let v = h * 3600 + m * 60;
            if o.starts_with('-') {
                -v
            } else {
                v
            }
        }
        _ => return None,
    };
    let leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
    let month_days = [
        31,
        if leap { 29 } else { 28 },
        31,
        30,
        31,
        30,
        31,
        31,
        30,
        31,
        30,
        31,
    ];
    let max_day = *month_days.get(usize::try_from(month - 1).ok()?)?;
    if day < 1 || day > max_day || hour > 23 || minute > 59 || second > 60 {
        return None;
    }
    Some(days_from_civil(year, month, day) * 86_400 + hour * 3600 + minute * 60 + second - offset)
}

/// Seconds since the epoch as `YYYY-MM-DDThh:mm:ssZ`.
fn rfc3339(secs: i64) -> String {
    let (d, s) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    // Howard Hinnant's civil_from_days
    let z = d + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!(
        "{year:04}-{month:02}-{day:02}T{:02}:{:02}:{:02}Z",
        s / 3600,
        s % 3600 / 60,
        s % 60
    )
}

fn asn1_time(unix: i64) -> Result<Asn1Time> {
    // time_t is 64 bits on every target we build for
    Ok(Asn1Time::from_unix(unix as _)?)
}

/// A certificate for `key` named `cn`, signed by `issuer` (its certificate
/// and key), or self-signed as a CA when `issuer` is `None`, valid for
/// `validity`.
fn certificate(
    cn: &str,
    key: &PKey<Private>,
    issuer: Option<(&X509, &PKey<Private>)>,
    validity: &Validity,
) -> Result<X509> {
    let subject = common_name(cn)?;
    let mut b = X509::builder()?;
    b.set_version(2)?;
    let serial = serial()?;
    b.set_serial_number(&serial)?;
    b.set_subject_name(&subject)?;
    b.set_pubkey(key)?;
    let from = match validity.not_before {
        Some(t) => asn1_time(t)?,
        None => asn1_time(unix_now() - BACKDATE_SECS)?,
    };
    let until = match validity.not_after {
        Some(t) => asn1_time(t)?,
        None => Asn1Time::days_from_now(VALID_DAYS)?,
    };
    b.set_not_before(&from)?;
    b.set_not_after(&until)?;
    let signer = match issuer {
        Some((cert, ikey)) => {
            b.set_issuer_name(cert.subject_name())?;
            b.append_extension(BasicConstraints::new().critical().build()?)?;
            b.append_extension(
                KeyUsage::new()
                    .critical()
                    .digital_signature()
                    .key_agreement()
                    .build()?,
            )?;
            ikey
        }
        None => {
            b.set_issuer_name(&subject)?;
            b.append_extension(BasicConstraints::new().critical().ca().build()?)?;
            b.append_extension(
                KeyUsage::new()
                    .critical()
                    .key_cert_sign()
                    .crl_sign()
                    .digital_signature()
                    .build()?,
            )?;
            let ski = SubjectKeyIdentifier::new().build(&b.x509v3_context(None, None))?;
            b.append_extension(ski)?;
            key
        }
    };
    b.sign(signer, MessageDigest::sha256())?;
    Ok(b.build())
}

/// `document` signed by `cert`/`key` as S/MIME (`openssl smime -sign -text`).
pub fn smime_sign(document: &[u8], cert: &X509, key: &PKey<Private>) -> Result<Vec<u8>> {
    let flags = Pkcs7Flags::DETACHED | Pkcs7Flags::TEXT;
    let certs = Stack::new()?;
    let p7 = Pkcs7::sign(cert, key, &certs, document, flags)?;
    Ok(p7.to_smime(document, flags)?)
}

struct Ca {
    cert: X509,
    key: PKey<Private>,
    cert_pem: Vec<u8>,
}

fn load_ca(dir: &Path, role: &str) -> Result<Ca> {
    let cert_pem = read(&dir.join("public").join(format!("{role}.cert.pem")))?;
    let key_pem = read(&dir.join("private").join(format!("{role}.key.pem")))?;
    Ok(Ca {
        cert: X509::from_pem(&cert_pem)?,
        key: PKey::private_key_from_pem(&key_pem)?,
        cert_pem,
    })
}

/// The governance document: join access control on, unauthenticated
/// participants refused, discovery and liveliness encrypted, RTPS messages
/// signed, every topic's data and metadata encrypted with read and write
/// access control (SROS2's default governance; docs/security.md).
pub fn governance_xml() -> String {
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-SECURITY/20170901/omg_shared_ca_governance.xsd">
  <domain_access_rules>
    <domain_rule>
      <domains>
        <id_range>
          <min>0</min>
          <max>{MAX_DOMAIN}</max>
        </id_range>
      </domains>
      <allow_unauthenticated_participants>false</allow_unauthenticated_participants>
      <enable_join_access_control>true</enable_join_access_control>
      <discovery_protection_kind>ENCRYPT</discovery_protection_kind>
      <liveliness_protection_kind>ENCRYPT</liveliness_protection_kind>
      <rtps_protection_kind>SIGN</rtps_protection_kind>
      <topic_access_rules>
        <topic_rule>
          <topic_expression>*</topic_expression>
          <enable_discovery_protection>true</enable_discovery_protection>
          <enable_liveliness_protection>true</enable_liveliness_protection>
          <enable_read_access_control>true</enable_read_access_control>
          <enable_write_access_control>true</enable_write_access_control>
          <metadata_protection_kind>ENCRYPT</metadata_protection_kind>
          <data_protection_kind>NONE</data_protection_kind>
        </topic_rule>
      </topic_access_rules>
    </domain_rule>
  </domain_access_rules>
</dds>
"#
    )
}

/// What one enclave may do, in DDS topic names.
#[derive(Debug, Default, Clone, PartialEq, Eq)]
pub struct Grant {
    /// Topics it may publish (`rt/state`, `rq/landRequest`, ...).
    pub publish: Vec<String>,
    /// Topics it may subscribe to.
    pub subscribe: Vec<String>,
}

fn push(v: &mut Vec<String>, s: String) {
    if !v.contains(&s) {
        v.push(s);
    }
}

/// A name of a profile in namespace `ns`, made absolute.
fn absolute(ns: &str, name: &str) -> String {
    if name.starts_with('/') {
        name.to_string()
    } else {
        format!("{}/{name}", ns.trim_end_matches('/'))
    }
}

/// The grants of a policy file in SROS2's format, by enclave path.
pub fn parse_policy(xml: &str) -> Result<Vec<(String, Grant)>> {
    let bad = |m: String| KeystoreError::Policy(format!("policy: {m}"));
    let doc = roxmltree::Document::parse(xml).map_err(|e| bad(e.to_string()))?;
    let root = doc.root_element();
    if root.tag_name().name() != "policy" {
        return Err(bad(format!(
            "expected <policy>, found <{}>",
            root.tag_name().name()
        )));
    }
    fn elems<'a, 'i>(n: roxmltree::Node<'a, 'i>, tag: &str) -> Vec<roxmltree::Node<'a, 'i>> {
        n.children()
            .filter(|c| c.is_element() && c.tag_name().name() == tag)
            .collect()
    }
    let mut out: Vec<(String, Grant)> = Vec::new();
    for enclaves in elems(root, "enclaves") {
        for enclave in elems(enclaves, "enclave") {
            let path = enclave
                .attribute("path")
                .ok_or_else(|| bad("<enclave> without path".into()))?;
            check_enclave_name(path).map_err(|e| bad(e.to_string()))?;
            let mut grant = Grant::default();
            for profiles in elems(enclave, "profiles") {
                for profile in elems(profiles, "profile") {
                    let ns = profile.attribute("ns").unwrap_or("/");
                    for c in profile.children().filter(|c| c.is_element()) {
                        let kind = c.tag_name().name();
                        let allowed = |attr: &str| -> Result<bool> {
                            match c.attribute(attr) {
                                None => Ok(false),
                                Some("ALLOW") => Ok(true),
                                Some(other) => Err(bad(format!(
                                    "<{kind} {attr}=\"{other}\"> in {path}: only ALLOW is supported"
                                ))),
                            }
                        };
                        let item = match kind {
                            "topics" => "topic",
                            "services" => "service",
                            other => {
                                return Err(bad(format!(
                                "<{other}> in {path}: only <topics> and <services> are supported"
                            )))
                            }
                        };
                        let names: Vec<String> = elems(c, item)
                            .into_iter()
                            .map(|t| absolute(ns, t.text().unwrap_or("").trim()))
                            .collect();
                        if kind == "topics" {
                            let (p, s) = (allowed("publish")?, allowed("subscribe")?);
                            for n in &names {
                                if p {
                                    push(&mut grant.publish, format!("rt{n}"));
                                }
                                if s {
                                    push(&mut grant.subscribe, format!("rt{n}"));
                                }
                            }
                        } else {
                            let (reply, request) = (allowed("reply")?, allowed("request")?);
                            for n in &names {
                                let (rq, rr) = (format!("rq{n}Request"), format!("rr{n}Reply"));
                                if reply {
                                    push(&mut grant.subscribe, rq.clone());
                                    push(&mut grant.publish, rr.clone());
                                }
                                if request {
                                    push(&mut grant.publish, rq);
                                    push(&mut grant.subscribe, rr);
                                }
                            }
                        }
                    }
                }
            }
            for v in [&mut grant.publish, &mut grant.subscribe] {
                push(v, "ros_discovery_info".into());
            }
            match out.iter_mut().find(|(p, _)| p == path) {
                Some((_, g)) => {
                    for t in grant.publish {
                        push(&mut g.publish, t);
                    }
                    for t in grant.subscribe {
                        push(&mut g.subscribe, t);
                    }
                }
                None => out.push((path.to_string(), grant)),
            }
        }
    }
    Ok(out)
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// The DDS permissions document of `enclave` (subject `CN=<enclave>`),
/// valid from a day ago ([`BACKDATE_SECS`]) to [`VALID_DAYS`] from now,
/// default DENY.
pub fn permissions_xml(enclave: &str, grant: &Grant) -> String {
    let now = chrono_like_now();
    let topics = |v: &[String]| {
        v.iter()
            .map(|t| format!("              <topic>{}</topic>\n", xml_escape(t)))
            .collect::<String>()
    };
    let mut rule = String::new();
    if !grant.publish.is_empty() {
        rule += &format!(
            "          <publish>\n            <topics>\n{}            </topics>\n          </publish>\n",
            topics(&grant.publish)
        );
    }
    if !grant.subscribe.is_empty() {
        rule += &format!(
            "          <subscribe>\n            <topics>\n{}            </topics>\n          </subscribe>\n",
            topics(&grant.subscribe)
        );
    }
    let e = xml_escape(enclave);
    format!(
        r#"<?xml version="1.0" encoding="UTF-8"?>
<dds xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance" xsi:noNamespaceSchemaLocation="http://www.omg.org/spec/DDS-Security/20170901/omg_shared_ca_permissions.xsd">
  <permissions>
    <grant name="{e}">
      <subject_name>CN={e}</subject_name>
      <validity>
        <not_before>{}</not_before>
        <not_after>{}</not_after>
      </validity>
      <allow_rule>
        <domains>
          <id_range>
            <min>0</min>
            <max>{MAX_DOMAIN}</max>
          </id_range>
        </domains>
{rule}      </allow_rule>
      <default>DENY</default>
    </grant>
  </permissions>
</dds>
"#,
        now.0, now.1
    )
}

/// Now − [`BACKDATE_SECS`] and now + [`VALID_DAYS`] as
/// `YYYY-MM-DDThh:mm:ss` (UTC), from the system clock (no date crate for
/// two timestamps).
fn chrono_like_now() -> (String, String) {
    let fmt = |offset: i64| {
        let mut t = rfc3339(unix_now() + offset);
        t.pop(); // the permissions' dateTime: no zone
        t
    };
    (fmt(-BACKDATE_SECS), fmt(i64::from(VALID_DAYS) * 86_400))
}

/// `create-keystore DIR`: the two CAs (kept if they exist; new ones valid
/// for `ca_validity`), the signed governance, and every enclave of the
/// shipped policy.
pub fn create_keystore(dir: &Path, ca_validity: &Validity) -> Result<Vec<String>> {
    for role in ["identity_ca", "permissions_ca"] {
        let cert_path = dir.join("public").join(format!("{role}.cert.pem"));
        if cert_path.exists() {
            continue;
        }
        let key = new_key()?;
        let cert = certificate(&format!("multirotor {role}"), &key, None, ca_validity)?;
        write_private(
            &dir.join("private").join(format!("{role}.key.pem")),
            &key.private_key_to_pem_pkcs8()?,
        )?;
        write(&cert_path, &cert.to_pem()?)?;
    }
    let pca = load_ca(dir, "permissions_ca")?;
    let gov = governance_xml();
    let enclaves = dir.join("enclaves");
    write(&enclaves.join("governance.xml"), gov.as_bytes())?;
    write(
        &enclaves.join("governance.p7s"),
        &smime_sign(gov.as_bytes(), &pca.cert, &pca.key)?,
    )?;
    let mut made = Vec::new();
    for (enclave, grant) in parse_policy(SHIPPED_POLICY)? {
        create_enclave_with(dir, &enclave, &grant, &Validity::default())?;
        made.push(enclave);
    }
    Ok(made)
}

/// The grant of `enclave` in the shipped policy; an enclave not in it may
/// subscribe to every topic and publish only `/rosout` and
/// `ros_discovery_info` (give it more with `create-permission`).
pub fn shipped_grant(enclave: &str) -> Result<Grant> {
    Ok(parse_policy(SHIPPED_POLICY)?
        .into_iter()
        .find(|(p, _)| p == enclave)
        .map(|(_, g)| g)
        .unwrap_or_else(|| Grant {
            publish: vec![
                "rt/rosout".into(),
                "rt/parameter_events".into(),
                "ros_discovery_info".into(),
            ],
            subscribe: vec!["*".into()],
        }))
}

/// `create-enclave DIR /NAME`: its key and certificate (CN=/NAME, signed by
/// the identity CA, valid for `validity`), the CAs' certificates, the
/// governance, and its permissions from the shipped policy
/// ([`shipped_grant`]; their own `<validity>` is always the default).
pub fn create_enclave(dir: &Path, enclave: &str, validity: &Validity) -> Result<()> {
    check_enclave_name(enclave).map_err(|e| KeystoreError::Policy(e.to_string()))?;
    create_enclave_with(dir, enclave, &shipped_grant(enclave)?, validity)
}

fn create_enclave_with(
    dir: &Path,
    enclave: &str,
    grant: &Grant,
    validity: &Validity,
) -> Result<()> {
    let ica = load_ca(dir, "identity_ca")?;
    let pca = load_ca(dir, "permissions_ca")?;
    let edir = enclave_dir(dir, enclave);
    let gov_path = dir.join("enclaves").join("governance.p7s");
    let gov = read(&gov_path)?;
    let key = new_key()?;
    let cert = certificate(enclave, &key, Some((&ica.cert, &ica.key)), validity)?;
    write_private(&edir.join("key.pem"), &key.private_key_to_pem_pkcs8()?)?;
    write(&edir.join("cert.pem"), &cert.to_pem()?)?;
    write(&edir.join("identity_ca.cert.pem"), &ica.cert_pem)?;
    write(&edir.join("permissions_ca.cert.pem"), &pca.cert_pem)?;
    write(&edir.join("governance.p7s"), &gov)?;
    write_permissions(dir, &pca, enclave, grant)
}

fn write_permissions(dir: &Path, pca: &Ca, enclave: &str, grant: &Grant) -> Result<()> {
    let edir = enclave_dir(dir, enclave);
    let xml = permissions_xml(enclave, grant);
    write(&edir.join("permissions.xml"), xml.as_bytes())?;
    write(
        &edir.join("permissions.p7s"),
        &smime_sign(xml.as_bytes(), &pca.cert, &pca.key)?,
    )
}

/// `create-permission DIR /NAME POLICY.xml`: the enclave's permissions from
/// its entry in that policy file (SROS2's format).
pub fn create_permission(dir: &Path, enclave: &str, policy: &Path) -> Result<()> {
    check_enclave_name(enclave).map_err(|e| KeystoreError::Policy(e.to_string()))?;
    let text = String::from_utf8(read(policy)?)
        .map_err(|_| KeystoreError::Policy(format!("{}: not UTF-8", policy.display())))?;
    let grant = parse_policy(&text)?
        .into_iter()
        .find(|(p, _)| p == enclave)
        .map(|(_, g)| g)
        .ok_or_else(|| {
            KeystoreError::Policy(format!(
                "{}: no <enclave path=\"{enclave}\">",
                policy.display()
            ))
        })?;
    let edir = enclave_dir(dir, enclave);
    if !edir.join("cert.pem").is_file() {
        return Err(KeystoreError::Policy(format!(
            "enclave {enclave} does not exist in {} (create-enclave first)",
            dir.display()
        )));
    }
    let pca = load_ca(dir, "permissions_ca")?;
    write_permissions(dir, &pca, enclave, &grant)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_policy_grants() {
        let p = parse_policy(SHIPPED_POLICY).unwrap();
        let names: Vec<&str> = p.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "/plant_node",
                "/allocator_node",
                "/stabilizer_node",
                "/detector_node",
                "/bag_record",
                "/bag_play",
                "/multirotor_launch",
                "/loop_bench",
                "/multirotor_foxglove",
                "/operator"
            ]
        );
        let grant = |name: &str| &p.iter().find(|(n, _)| n == name).unwrap().1;
        let pubs = |name: &str, t: &str| grant(name).publish.iter().any(|x| x == t);
        let subs = |name: &str, t: &str| grant(name).subscribe.iter().any(|x| x == t);
        // each node writes what it publishes and reads what it uses, nothing else
        assert!(pubs("/plant_node", "rt/state") && !subs("/plant_node", "rt/state"));
        assert!(subs("/plant_node", "rt/fault_set") && !pubs("/plant_node", "rt/fault_set"));
        assert!(!pubs("/plant_node", "rt/motor_command") && !pubs("/plant_node", "rt/allocation"));
        assert!(pubs("/stabilizer_node", "rt/motor_command"));
        assert!(subs("/stabilizer_node", "rt/state") && subs("/stabilizer_node", "rt/state_gated"));
        assert!(!pubs("/stabilizer_node", "rt/fault_set"));
        assert!(pubs("/allocator_node", "rt/allocation"));
        assert!(
            subs("/allocator_node", "rt/fault_set")
                && subs("/allocator_node", "rt/detected_fault_set")
        );
        assert!(
            pubs("/multirotor_launch", "rt/fault_set") && !pubs("/multirotor_launch", "rt/state")
        );
        // the stabilizer serves land, the bridge calls it; own parameter services only
        assert!(
            subs("/stabilizer_node", "rq/landRequest") && pubs("/stabilizer_node", "rr/landReply")
        );
        assert!(pubs("/multirotor_foxglove", "rq/landRequest"));
        assert!(subs("/plant_node", "rq/plant_node/*Request"));
        assert!(!subs("/plant_node", "rq/stabilizer_node/*Request"));
        // the recorder reads everything and writes nothing of the node set
        assert!(subs("/bag_record", "rt/motor_command") && !pubs("/bag_record", "rt/fault_set"));
        for g in p.iter().map(|(_, g)| g) {
            assert!(g.publish.iter().any(|x| x == "ros_discovery_info"));
            assert!(g.subscribe.iter().any(|x| x == "ros_discovery_info"));
        }
        let (_, op) = &p[9];
        for t in [
            "rt/fault_set",
            "rt/flight_state",
            "rt/goal_pose",
            "rt/disturbance",
            "rt/wind",
        ] {
            assert!(op.publish.iter().any(|x| x == t), "{t}");
        }
        // the operator reads the state but does not write it
        assert!(op.subscribe.iter().any(|x| x == "rt/state"));
        assert!(!op
            .publish
            .iter()
            .any(|x| x == "rt/state" || x == "rt/motor_command"));
        // a client, not a server
        assert!(op.publish.iter().any(|x| x == "rq/*Request"));
        assert!(!op.publish.iter().any(|x| x == "rr/*Reply"));
    }

    #[test]
    fn policy_names_and_errors() {
        let p = parse_policy(
            r#"<policy version="0.2.0"><enclaves><enclave path="/a">
            <profiles><profile ns="/ns" node="n">
            <topics publish="ALLOW"><topic>x</topic><topic>/abs</topic></topics>
            <services reply="ALLOW"><service>s</service></services>
            </profile></profiles></enclave></enclaves></policy>"#,
        )
        .unwrap();
        assert_eq!(
            p[0].1,
            Grant {
                publish: vec![
                    "rt/ns/x".into(),
                    "rt/abs".into(),
                    "rr/ns/sReply".into(),
                    "ros_discovery_info".into()
                ],
                subscribe: vec!["rq/ns/sRequest".into(), "ros_discovery_info".into()],
            }
        );
        for bad in [
            r#"<nopolicy/>"#,
            r#"<policy><enclaves><enclave path="a"/></enclaves></policy>"#,
            r#"<policy><enclaves><enclave path="/a"><profiles><profile><topics publish="DENY"><topic>x</topic></topics></profile></profiles></enclave></enclaves></policy>"#,
            r#"<policy><enclaves><enclave path="/a"><profiles><profile><actions call="ALLOW"/></profile></profiles></enclave></enclaves></policy>"#,
            "<policy",
        ] {
            assert!(parse_policy(bad).is_err(), "{bad}");
        }
    }

    #[test]
    fn dates() {
        let (a, b) = chrono_like_now();
        assert_eq!(a.len(), 19, "{a}");
        assert_eq!(&a[4..5], "-");
        assert_eq!(&a[10..11], "T");
        let (ya, yb): (i32, i32) = (a[..4].parse().unwrap(), b[..4].parse().unwrap());
        assert!((9..=11).contains(&(yb - ya)), "{a} {b}");
        assert!(ya >= 2024, "{a}");
        // a day before now, as the certificates
        let from = parse_rfc3339(&format!("{a}Z")).unwrap();
        assert!((unix_now() - BACKDATE_SECS - from).abs() < 60, "{a}");
    }

    #[test]
    fn rfc3339_times() {
        assert_eq!(parse_rfc3339("1970-01-01T00:00:00Z"), Some(0));
        assert_eq!(parse_rfc3339("2023-07-23T08:28:36Z"), Some(1_690_100_916));
        assert_eq!(
            parse_rfc3339("2023-07-23T10:28:36+02:00"),
            Some(1_690_100_916)
        );
        assert_eq!(
            parse_rfc3339("2023-07-23T07:28:36-01:00"),
            Some(1_690_100_916)
        );
        assert_eq!(parse_rfc3339("2024-02-29T00:00:00Z"), Some(1_709_164_800));
        for bad in [
            "2023-02-29T00:00:00Z",
            "2023-13-01T00:00:00Z",
            "2023-07-23 08:28:36",
            "2023-07-23T08:28:36",
            "2023-07-23T24:00:00Z",
            "2023-07-23T08:28:36+2:00",
            "+023-07-23T08:28:36Z",
            "yesterday",
        ] {
            assert_eq!(parse_rfc3339(bad), None, "{bad}");
        }
        for t in [0, 1_690_100_916, 1_709_164_800, 4_102_444_800] {
            assert_eq!(parse_rfc3339(&rfc3339(t)), Some(t));
        }
    }

    #[test]
    fn certificates_with_given_dates() {
        let v =
            Validity::parse(Some("2020-01-01T00:00:00Z"), Some("2021-06-30T12:00:00Z")).unwrap();
        let key = new_key().unwrap();
        let cert = certificate("dated", &key, None, &v).unwrap();
        let text = |t: &openssl::asn1::Asn1TimeRef| t.to_string();
        assert_eq!(text(cert.not_before()), "Jan  1 00:00:00 2020 GMT");
        assert_eq!(text(cert.not_after()), "Jun 30 12:00:00 2021 GMT");
        // past 2049, GeneralizedTime (RFC 5280); OpenSSL reads it back
        let v = Validity::parse(None, Some("2060-01-01T00:00:00Z")).unwrap();
        let cert = certificate("far", &key, None, &v).unwrap();
        assert_eq!(text(cert.not_after()), "Jan  1 00:00:00 2060 GMT");
        // the default: from a day ago (as SROS2) to ten years from now
        let cert = certificate("default", &key, None, &Validity::default()).unwrap();
        let now = Asn1Time::days_from_now(0).unwrap();
        let secs = |d: openssl::asn1::TimeDiff| i64::from(d.days) * 86_400 + i64::from(d.secs);
        let from = secs(now.diff(cert.not_before()).unwrap());
        assert!((from + BACKDATE_SECS).abs() < 60, "{from}");
        let until = secs(now.diff(cert.not_after()).unwrap());
        assert!(
            (until - i64::from(VALID_DAYS) * 86_400).abs() < 60,
            "{until}"
        );
        // an end before the beginning, or a bad time, is refused
        assert!(
            Validity::parse(Some("2021-01-01T00:00:00Z"), Some("2020-01-01T00:00:00Z")).is_err()
        );
        let e = Validity::parse(None, Some("tomorrow"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("--not-after") && e.contains("RFC 3339"), "{e}");
    }

    #[test]
    fn signed_documents_verify_with_openssl() {
        let key = new_key().unwrap();
        let cert = certificate("test ca", &key, None, &Validity::default()).unwrap();
        let doc = governance_xml();
        let smime = smime_sign(doc.as_bytes(), &cert, &key).unwrap();
        let text = String::from_utf8(smime.clone()).unwrap();
        assert!(text.contains("multipart/signed"), "{text}");
        // verify against the CA as RustDDS does (signature over the text/plain part)
        let (p7, content) = Pkcs7::from_smime(&smime).unwrap();
        let content = content.unwrap();
        let mut store = openssl::x509::store::X509StoreBuilder::new().unwrap();
        store.add_cert(cert.clone()).unwrap();
        let store = store.build();
        let mut out = Vec::new();
        p7.verify(
            &Stack::new().unwrap(),
            &store,
            Some(&content),
            Some(&mut out),
            Pkcs7Flags::TEXT,
        )
        .unwrap();
        // the text/plain canonical form: CRLF line ends
        let out = String::from_utf8(out).unwrap();
        assert!(out == doc.replace('\n', "\r\n"), "{out}");
        // another CA's certificate does not verify it
        let other_key = new_key().unwrap();
        let other = certificate("other ca", &other_key, None, &Validity::default()).unwrap();
        let mut store = openssl::x509::store::X509StoreBuilder::new().unwrap();
        store.add_cert(other).unwrap();
        let store = store.build();
        assert!(p7
            .verify(
                &Stack::new().unwrap(),
                &store,
                Some(&content),
                None,
                Pkcs7Flags::TEXT
            )
            .is_err());
    }
}
