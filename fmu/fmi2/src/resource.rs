//! `fmuResourceLocation` (FMI 2.0 §2.1.6: a URI, RFC 3986) to a local path.

use std::path::PathBuf;

use percent_encoding::percent_decode_str;

/// Why a resource location is not a usable local folder.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum ResourceLocationError {
    #[error("resource location {0:?} is not a file: URI")]
    NotFileUri(String),
    #[error("resource location {0:?} names a remote host; only local files are supported")]
    RemoteHost(String),
    #[error("resource location {0:?} is not an absolute path")]
    NotAbsolute(String),
    #[error("resource location {0:?} has invalid percent-encoding (not UTF-8)")]
    BadEncoding(String),
}

/// Turns `file:///a/b`, `file:/a/b`, `file://localhost/a/b` (with or without a
/// trailing slash, percent-encoded) into `/a/b`.
pub fn resource_path(uri: &str) -> Result<PathBuf, ResourceLocationError> {
    let rest = uri
        .strip_prefix("file:")
        .or_else(|| uri.strip_prefix("FILE:"))
        .ok_or_else(|| ResourceLocationError::NotFileUri(uri.to_owned()))?;
    let path = match rest.strip_prefix("//") {
        Some(authority_and_path) => {
            let slash = authority_and_path
                .find('/')
                .unwrap_or(authority_and_path.len());
            let (host, path) = authority_and_path.split_at(slash);
            if !(host.is_empty() || host.eq_ignore_ascii_case("localhost")) {
                return Err(ResourceLocationError::RemoteHost(uri.to_owned()));
            }
            path
        }
        None => rest,
    };
    if !path.starts_with('/') {
        return Err(ResourceLocationError::NotAbsolute(uri.to_owned()));
    }
    let decoded = percent_decode_str(path)
        .decode_utf8()
        .map_err(|_| ResourceLocationError::BadEncoding(uri.to_owned()))?;
    let trimmed = decoded.trim_end_matches('/');
    Ok(PathBuf::from(if trimmed.is_empty() {
        "/"
    } else {
        trimmed
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn accepts_the_forms_tools_pass() {
        for uri in [
            "file:///tmp/fmu/resources",
            "file:///tmp/fmu/resources/",
            "file:/tmp/fmu/resources",
            "file://localhost/tmp/fmu/resources/",
        ] {
            assert_eq!(
                resource_path(uri),
                Ok(PathBuf::from("/tmp/fmu/resources")),
                "{uri}"
            );
        }
    }

    #[test]
    fn decodes_percent_encoding() {
        assert_eq!(
            resource_path("file:///tmp/my%20fmu/r%C3%A9sources/"),
            Ok(PathBuf::from("/tmp/my fmu/résources"))
        );
    }

    #[test]
    fn rejects_what_is_not_a_local_file_uri() {
        use ResourceLocationError::*;
        /// The variant each URI must be refused with, built from the URI.
        type Expected = fn(String) -> ResourceLocationError;
        let cases: [(&str, Expected); 5] = [
            ("/tmp/x", NotFileUri),
            ("http://x/y", NotFileUri),
            ("file://server/x", RemoteHost),
            ("file:x/y", NotAbsolute),
            ("file:///x%FF", BadEncoding),
        ];
        for (uri, error) in cases {
            assert_eq!(resource_path(uri), Err(error(uri.to_owned())), "{uri}");
        }
    }
}
