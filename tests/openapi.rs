//! The committed OpenAPI document is the one the code generates; regenerate it with
//! `cargo run -- openapi > openapi/openapi.json`.
#![allow(clippy::unwrap_used, clippy::expect_used, clippy::panic)]

#[test]
fn committed_openapi_matches_the_code() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("openapi/openapi.json");
    let committed = std::fs::read_to_string(&path).unwrap();
    let generated = urmotion::api::openapi::document();
    assert!(
        committed == generated,
        "openapi/openapi.json is out of date; run `cargo run -- openapi > openapi/openapi.json` and commit it"
    );
    // Every operation documents its answers, and every error answer is a problem document.
    let doc: serde_json::Value = serde_json::from_str(&generated).unwrap();
    for (path, item) in doc["paths"].as_object().unwrap() {
        for (method, op) in item.as_object().unwrap() {
            let responses = op["responses"].as_object().unwrap();
            assert!(!responses.is_empty(), "{method} {path} documents no response");
            for (status, response) in responses {
                let response = match response["$ref"].as_str() {
                    Some(name) => &doc["components"]["responses"][name.rsplit('/').next().unwrap()],
                    None => response,
                };
                if status.starts_with('4') || status.starts_with('5') {
                    assert!(
                        response["content"].get("application/problem+json").is_some(),
                        "{method} {path} {status}"
                    );
                }
            }
        }
    }
}
