//! Checkpoint I/O: the safe `.pt` reader, the DSG ↔ OHGesture key map and the key/shape checks.

use fileio::fixture;
use model::checkpoint::{keys, read_pt, read_safetensors};
use model::{Checkpoint, Error, Variant};
use std::io::Write;
use std::path::Path;

/// Writes a torch.save-style zip whose `archive/data.pkl` is `pickle`.
fn write_pt(path: &Path, pickle: &[u8]) {
    let mut zip = zip::ZipWriter::new(std::fs::File::create(path).unwrap());
    let stored = zip::write::FileOptions::default().compression_method(zip::CompressionMethod::Stored);
    zip.start_file("archive/data.pkl", stored).unwrap();
    zip.write_all(pickle).unwrap();
    zip.start_file("archive/byteorder", stored).unwrap();
    zip.write_all(b"little").unwrap();
    zip.finish().unwrap();
}

#[test]
fn a_pickle_calling_anything_but_the_tensor_rebuilders_is_rejected() {
    let dir = tempfile::tempdir().unwrap();
    let cases: [(&str, &[u8]); 2] = [
        ("os.system", b"\x80\x02cos\nsystem\nX\x0a\x00\x00\x00echo pwned\x85R."),
        ("builtins.eval", b"\x80\x04\x8c\x08builtins\x94\x8c\x04eval\x94\x93\x8c\x0c__import__()\x85R."),
    ];
    for (global, pickle) in cases {
        let path = dir.path().join("evil.pt");
        write_pt(&path, pickle);
        let err = Checkpoint::load(&path, None).unwrap_err();
        assert!(matches!(&err, Error::UnsafePickle { global: g, .. } if g == global), "{err:?}");
        let message = err.to_string();
        assert!(message.contains("evil.pt") && message.contains(global), "{message}");
    }
}

/// Found by `fuzz/pt_read`: a central directory that declares a 1.3 GB pickle in an 800-byte file
/// must be an error, not a 1.3 GB buffer.
#[test]
fn declared_member_sizes_decide_no_allocation() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("claims.pt");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    let stored = zip::write::FileOptions::default().compression_method(zip::CompressionMethod::Stored);
    zip.start_file("archive/data.pkl", stored).unwrap();
    zip.write_all(b"\x80\x02}q\x00.").unwrap();
    zip.finish().unwrap();
    let mut bytes = std::fs::read(&path).unwrap();
    let central = bytes.windows(4).position(|w| w == b"PK\x01\x02").unwrap();
    bytes[central + 20..central + 24].copy_from_slice(&4_278_190_337u32.to_le_bytes());
    bytes[central + 24..central + 28].copy_from_slice(&1_347_092_739u32.to_le_bytes());
    std::fs::write(&path, &bytes).unwrap();
    let err = read_pt(&path).unwrap_err().to_string();
    assert!(err.contains("claims.pt") && err.contains("data.pkl"), "{err}");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn a_zip_without_a_pickle_or_a_truncated_file_is_a_format_error() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("empty.pt");
    let mut zip = zip::ZipWriter::new(std::fs::File::create(&path).unwrap());
    zip.start_file("archive/version", zip::write::FileOptions::default()).unwrap();
    zip.write_all(b"3\n").unwrap();
    zip.finish().unwrap();
    let err = read_pt(&path).unwrap_err().to_string();
    assert!(err.contains("empty.pt") && err.contains("data.pkl"), "{err}");
    let Some(real) = fixture("golden/dsg_random_init_state_dict.pt") else { return };
    let bytes = std::fs::read(real).unwrap();
    std::fs::write(&path, &bytes[..bytes.len() / 2]).unwrap();
    assert!(matches!(Checkpoint::load(&path, None), Err(Error::Format { .. })));
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn dsg_pt_reads_with_its_shared_storage_and_maps_onto_the_ohgesture_names() {
    let (Some(pt), Some(st), Some(map)) = (
        fixture("golden/dsg_random_init_state_dict.pt"),
        fixture("golden/ohg_random_init.safetensors"),
        fixture("golden/dsg_to_ohg_key_map.json"),
    ) else {
        return;
    };
    let dsg = read_pt(&pt).unwrap();
    assert_eq!(dsg.len(), 115);
    let (a, b) = (&dsg["sequence_pos_encoder.pe"], &dsg["embed_timestep.sequence_pos_encoder.pe"]);
    assert_eq!(a.shape, vec![5000, 1, 256]);
    assert_eq!(a, b, "the two pe buffers share one storage");
    assert_eq!(a.data[1], 1.0, "pe[0, 0, 1] = cos(0)");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(map).unwrap()).unwrap();
    let pairs = json["dsg_to_ohg"].as_object().unwrap();
    assert_eq!(pairs.len(), 115);
    for (d, o) in pairs {
        assert_eq!(keys::dsg_to_ohg(d), o.as_str().unwrap(), "rename of {d}");
        assert_eq!(keys::ohg_to_dsg(o.as_str().unwrap()), *d);
    }
    let ohg_only: Vec<&str> =
        json["ohg_only"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    let mut canonical: Vec<String> = dsg.keys().map(|k| keys::dsg_to_ohg(k)).collect();
    canonical.extend(ohg_only.iter().map(|s| s.to_string()));
    canonical.sort();
    let ohg: Vec<String> = read_safetensors(&st).unwrap().into_keys().collect();
    assert_eq!(canonical, ohg);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn variant_overrides_are_checked_against_the_keys() {
    let (Some(pt), Some(st)) =
        (fixture("golden/dsg_random_init_state_dict.pt"), fixture("golden/ohg_random_init.safetensors"))
    else {
        return;
    };
    let err = Checkpoint::load(&pt, Some(Variant::Ohgesture)).unwrap_err().to_string();
    assert!(err.contains("missing keys: text_linear_encoder.text_feature_map"), "{err}");
    let err = Checkpoint::load(&st, Some(Variant::Dsg)).unwrap_err().to_string();
    assert!(err.contains("unexpected keys: text_linear_encoder.text_feature_map"), "{err}");
    let ours = Checkpoint::load(&st, Some(Variant::Ohgesture)).unwrap();
    assert_eq!(ours.config.variant, Variant::Ohgesture);
    // A folder written for one variant and reloaded keeps it unless overridden.
    let dir = tempfile::tempdir().unwrap();
    ours.save_folder(dir.path()).unwrap();
    assert_eq!(Checkpoint::load(dir.path(), None).unwrap().config.variant, Variant::Ohgesture);
    let compat = Checkpoint::load(dir.path(), Some(Variant::OhgestureCompat)).unwrap();
    assert_eq!(compat.config.variant, Variant::OhgestureCompat);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn shape_mismatches_are_listed() {
    let Some(pt) = fixture("golden/dsg_random_init_state_dict.pt") else { return };
    let dir = tempfile::tempdir().unwrap();
    Checkpoint::load(&pt, None).unwrap().save_folder(dir.path()).unwrap();
    std::fs::write(dir.path().join("config.toml"), "variant = \"dsg\"\n[network]\nff = 512\n").unwrap();
    let err = Checkpoint::load(dir.path(), None).unwrap_err().to_string();
    assert!(
        err.contains("seqTransEncoder.layers.0.linear1.weight: [1024, 256], expected [512, 256]"),
        "{err}"
    );
    assert!(err.contains("seqTransEncoder.layers.7.linear2.weight"), "{err}");
}
