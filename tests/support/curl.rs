//! HTTP requests through curl, the tool an operator checks a metrics port with: a GET with a
//! bearer token and a CA to trust, as given.

use std::process::Command;

/// GETs `url` with curl, with `token` as a bearer header and `ca` trusted if given; returns
/// the status code and the body.
pub fn curl_get(url: &str, token: Option<&str>, ca: Option<&str>) -> (u16, String) {
    let mut curl = Command::new("curl");
    curl.args(["-sS", "--max-time", "10", "-w", "\n%{http_code}"]);
    if let Some(token) = token {
        curl.args(["-H", &format!("Authorization: Bearer {token}")]);
    }
    if let Some(ca) = ca {
        curl.args(["--cacert", ca]);
    }
    let output = curl.arg(url).output().expect("running curl");
    assert!(output.status.success(), "curl {url}: {output:?}");
    let text = String::from_utf8(output.stdout).expect("UTF-8");
    let (body, code) = text.rsplit_once('\n').expect("a status code");
    (code.parse().expect("a numeric status"), body.to_string())
}
