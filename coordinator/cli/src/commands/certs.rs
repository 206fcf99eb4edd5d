//! `trot certs`: what a coordinator beyond loopback needs, made without openssl: a private CA,
//! a server certificate it signs for the names clients and workers dial, a client
//! certificate it signs (for coordinators that require one, `--tls-client-ca`), and the
//! worker and client tokens. Every deploy recipe gets its files from here.
//!
//! Keys and tokens are written readable by their owner only. Nothing is overwritten: a
//! folder that already holds one of the files is refused, so a second run cannot silently
//! replace the certificates a running cluster trusts.

use crate::cli::CertsArgs;
use crate::exit::InvalidInput;
use rcgen::{
    BasicConstraints, CertificateParams, DnType, ExtendedKeyUsagePurpose, IsCa, Issuer, KeyPair,
};
use std::io::Write;
use std::os::unix::fs::OpenOptionsExt;
use std::path::Path;

/// The files written, in the order written.
pub const FILES: [&str; 8] = [
    "ca.pem",
    "ca-key.pem",
    "server.pem",
    "server-key.pem",
    "client.pem",
    "client-key.pem",
    "worker-token",
    "client-token",
];

pub fn run(args: &CertsArgs) -> anyhow::Result<()> {
    let out = &args.out;
    if let Some(existing) = FILES.iter().map(|f| out.join(f)).find(|p| p.exists()) {
        return Err(InvalidInput(format!(
            "{} exists: trot certs writes a new CA and tokens and never replaces files; \
             choose another --out",
            existing.display()
        ))
        .into());
    }
    if args.server_names.is_empty() {
        return Err(InvalidInput("give at least one --server-name".into()).into());
    }
    std::fs::create_dir_all(out)?;
    let not_after = rcgen::date_time_ymd(this_year() + i32::from(args.years), 1, 1);

    let ca_key = KeyPair::generate()?;
    let mut ca_params = CertificateParams::new(Vec::<String>::new())?;
    ca_params.is_ca = IsCa::Ca(BasicConstraints::Constrained(0));
    ca_params
        .distinguished_name
        .push(DnType::CommonName, "trot cluster CA");
    ca_params.not_after = not_after;
    let ca_cert = ca_params.self_signed(&ca_key)?;
    write(out, "ca.pem", &ca_cert.pem(), false)?;
    write(out, "ca-key.pem", &ca_key.serialize_pem(), true)?;
    let issuer = Issuer::new(ca_params, ca_key);

    let signed = |names: Vec<String>, usage: ExtendedKeyUsagePurpose, stem: &str| {
        let key = KeyPair::generate()?;
        let mut params = CertificateParams::new(names.clone())
            .map_err(|e| InvalidInput(format!("certificate names {names:?}: {e}")))?;
        params
            .distinguished_name
            .push(DnType::CommonName, names[0].as_str());
        params.extended_key_usages = vec![usage];
        params.not_after = not_after;
        let cert = params.signed_by(&key, &issuer)?;
        write(out, &format!("{stem}.pem"), &cert.pem(), false)?;
        write(out, &format!("{stem}-key.pem"), &key.serialize_pem(), true)
    };
    signed(
        args.server_names.clone(),
        ExtendedKeyUsagePurpose::ServerAuth,
        "server",
    )?;
    signed(
        vec![args.client_name.clone()],
        ExtendedKeyUsagePurpose::ClientAuth,
        "client",
    )?;
    write(out, "worker-token", &token(), true)?;
    write(out, "client-token", &token(), true)?;
    crate::commands::print(&format!(
        "wrote {} in {} (server names: {}; valid until {}-01-01)\n",
        FILES.join(", "),
        out.display(),
        args.server_names.join(", "),
        this_year() + i32::from(args.years),
    ))
}

/// A bearer token: 32 random bytes, hex.
fn token() -> String {
    let bytes: [u8; 32] = rand::random();
    let mut text: String = bytes.iter().map(|b| format!("{b:02x}")).collect();
    text.push('\n');
    text
}

/// Creates `name` in `folder` (never replacing a file), mode 0600 when `private`.
fn write(folder: &Path, name: &str, content: &str, private: bool) -> anyhow::Result<()> {
    let path = folder.join(name);
    let mut file = std::fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .mode(if private { 0o600 } else { 0o644 })
        .open(&path)
        .map_err(|e| anyhow::anyhow!("writing {}: {e}", path.display()))?;
    file.write_all(content.as_bytes())?;
    Ok(())
}

/// The current year (UTC), for the certificates' validity.
fn this_year() -> i32 {
    let days = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs() / 86_400);
    // Whole years of 365.2425 days since 1970: off by at most a day around New Year.
    1970 + (days * 10_000 / 3_652_425) as i32
}
