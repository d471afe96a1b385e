//! Arbitrary bytes through the RTDE codec, both directions and both protocol versions: no
//! panic, and whatever decodes re-encodes to bytes that decode to the same package.
#![no_main]

use libfuzzer_sys::fuzz_target;
use urmotion::backend::rtde::codec::{ClientPackage, DataType, ServerPackage, decode_values, split_package};

fuzz_target!(|data: &[u8]| {
    // The first byte picks a recipe for the data-package bodies.
    let types: Vec<DataType> =
        data.iter().take(4).map(|b| DataType::ALL[*b as usize % DataType::ALL.len()]).collect();
    let mut rest = data;
    while let Ok(Some(raw)) = split_package(rest) {
        for version in [1, 2] {
            if let Ok(package) = ClientPackage::decode(raw.kind, raw.payload, version) {
                if let Ok(bytes) = package.encode(version) {
                    let again = split_package(&bytes).unwrap().unwrap();
                    let back = ClientPackage::decode(again.kind, again.payload, version).unwrap();
                    assert_eq!(back.encode(version).unwrap(), bytes);
                }
                if let ClientPackage::Data { body, .. } = &package {
                    let _ = decode_values(&types, body);
                }
            }
            if let Ok(package) = ServerPackage::decode(raw.kind, raw.payload, version) {
                if let Ok(bytes) = package.encode(version) {
                    let again = split_package(&bytes).unwrap().unwrap();
                    let back = ServerPackage::decode(again.kind, again.payload, version).unwrap();
                    assert_eq!(back.encode(version).unwrap(), bytes);
                }
                if let ServerPackage::Data { body, .. } = &package {
                    let _ = decode_values(&types, body);
                }
            }
        }
        rest = &rest[raw.len..];
    }
});
