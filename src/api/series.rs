//! The series of a study: each method under each certificate, named as the answer names them.

use super::codesign::{CodesignRequest, MethodDto};
use super::spec::CertificateDto;
use crate::model::ValidationError;

/// One curve of a study: a method under a certificate.
#[derive(Debug, Clone, PartialEq)]
pub struct StudySeries {
    /// `exact`, or `exact/theorem1_linear` when the study has several certificates.
    pub name: String,
    /// The method.
    pub method: MethodDto,
    /// The certificate designed under.
    pub certificate: CertificateDto,
}

/// The name `value` has on the wire (a snake_case enum's string).
pub fn wire<T: serde::Serialize>(value: T) -> String {
    serde_json::to_value(value)
        .ok()
        .and_then(|v| v.as_str().map(str::to_string))
        .unwrap_or_default()
}

/// The series of a study: every method under every certificate, the methods and certificates
/// defaulting to the request's own. An almost-sure design is one LP whatever the method, so it
/// is one series.
pub fn study_series(
    field: &str,
    methods: Option<&[MethodDto]>,
    certificates: Option<&[CertificateDto]>,
    base: &CodesignRequest,
) -> Result<Vec<StudySeries>, ValidationError> {
    let base_certificate = base
        .stability
        .as_ref()
        .and_then(|s| s.certificate)
        .unwrap_or_default();
    let methods = match methods {
        Some([]) => return Err(ValidationError::new(format!("{field}.methods"), "is empty")),
        Some(m) => m.to_vec(),
        None => vec![base.method.unwrap_or_default()],
    };
    let certificates = match certificates {
        Some([]) => {
            return Err(ValidationError::new(
                format!("{field}.certificates"),
                "is empty",
            ));
        }
        Some(c) => c.to_vec(),
        None => vec![base_certificate],
    };
    for (i, c) in certificates.iter().enumerate() {
        if matches!(c, CertificateDto::FirstMoment | CertificateDto::MeanSquare) {
            return Err(ValidationError::new(
                format!("{field}.certificates[{i}]"),
                format!(
                    "{} certifies a policy but cannot be designed under: give theorem1, \
                     theorem1_linear or almost_sure (every result reports its MATI anyway)",
                    wire(c)
                ),
            ));
        }
    }
    let several = certificates.len() > 1;
    let mut out: Vec<StudySeries> = Vec::new();
    for &certificate in &certificates {
        let methods = if certificate == CertificateDto::AlmostSure {
            vec![MethodDto::Lp]
        } else {
            methods.clone()
        };
        for method in methods {
            let name = match (certificate, several) {
                (CertificateDto::AlmostSure, _) => wire(certificate),
                (_, false) => wire(method),
                (_, true) => format!("{}/{}", wire(method), wire(certificate)),
            };
            if !out.iter().any(|s| s.name == name) {
                out.push(StudySeries {
                    name,
                    method,
                    certificate,
                });
            }
        }
    }
    Ok(out)
}
