//! Tests of the dataset format: npy/npz, records, the loader and the split rule.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shared_types::Pose7;
use shared_types::messages::{Point3f, SkillKind};

use crate::dataset::Dataset;
use crate::npy::{Dtype, NpyArray, read_npz, write_npz};
use crate::record::{MASK_HEIGHT_M, Record, table_mask};
use crate::split::{self, Split, is_test_size, is_validation_size, sample_size, sizes_of};

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos();
    let dir = std::env::temp_dir().join(format!("rpo_{tag}_{}_{nanos}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn record(k: u64, full: usize) -> Record {
    let p = |i: usize| Point3f::new(0.4 + i as f32 * 1e-3, -0.01 * k as f32, i as f32 * 5e-4);
    let points: Vec<Point3f> = (0..100).map(p).collect();
    let t = Isometry3::from_parts(
        Translation3::new(0.01, 0.02, 0.0),
        UnitQuaternion::from_axis_angle(&Vector3::z_axis(), 0.3),
    );
    Record {
        skill: SkillKind::PushLeft,
        mask: table_mask(&points, &t, MASK_HEIGHT_M),
        full_points: (0..full).map(p).collect(),
        points,
        palm_right: None,
        palm_left: Some(Pose7 {
            pos: [0.3, 0.1, 0.05],
            quat_xyzw: [0.0, 0.0, 0.6, 0.8],
        }),
        transform: Pose7::from_isometry(&t),
        dims: [0.05, 0.1, 0.035],
        start_pose: Pose7 {
            pos: [0.35, 0.1, 0.0175],
            quat_xyzw: [0.0, 0.0, 0.0, 1.0],
        },
        start_id: k * 3,
    }
}

#[test]
fn npy_header_is_aligned_and_parses_back() {
    for shape in [vec![], vec![0], vec![7], vec![3, 100, 3]] {
        let n: usize = shape.iter().product();
        let values: Vec<f64> = (0..n).map(|i| i as f64 * 0.5 - 3.0).collect();
        let a = NpyArray::new(&shape, &values).unwrap();
        let header = a.header();
        assert_eq!(header.len() % 64, 0, "data starts 64-aligned");
        assert_eq!(*header.last().unwrap(), b'\n');
        let back = NpyArray::from_bytes("a", &a.to_bytes()).unwrap();
        assert_eq!(back, a);
        assert_eq!(back.values::<f64>("a").unwrap(), values);
        assert!(back.values::<f32>("a").is_err(), "dtype is checked");
    }
    let text = String::from_utf8(NpyArray::new(&[2], &[1u8, 0]).unwrap().header()[10..].to_vec());
    assert_eq!(
        text.unwrap().trim_end(),
        "{'descr': '|u1', 'fortran_order': False, 'shape': (2,), }"
    );
    assert!(NpyArray::new(&[2, 2], &[1i32, 2, 3]).is_none());
}

#[test]
fn npy_reader_takes_numpy_headers_and_rejects_garbage() {
    // As numpy 1.x writes it: no trailing comma variations, version 1.0.
    let dict = "{'descr': '<i8', 'fortran_order': False, 'shape': (2, 1), }";
    let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
    let padded = format!("{dict:<117}\n");
    bytes.extend_from_slice(&(padded.len() as u16).to_le_bytes());
    bytes.extend_from_slice(padded.as_bytes());
    bytes.extend_from_slice(&5i64.to_le_bytes());
    bytes.extend_from_slice(&(-6i64).to_le_bytes());
    let a = NpyArray::from_bytes("x", &bytes).unwrap();
    assert_eq!((a.dtype, a.shape.clone()), (Dtype::I64, vec![2, 1]));
    assert_eq!(a.values::<i64>("x").unwrap(), vec![5, -6]);
    // Truncated data, bad magic, Fortran order.
    assert!(NpyArray::from_bytes("x", &bytes[..bytes.len() - 1]).is_err());
    assert!(NpyArray::from_bytes("x", b"NUMPY\x01\x00\x00\x00").is_err());
    let mut f = bytes.clone();
    let at = f.windows(5).position(|w| w == b"False").unwrap();
    f[at..at + 5].copy_from_slice(b"True ");
    assert!(NpyArray::from_bytes("x", &f).is_err());
}

#[test]
fn npz_round_trip_is_byte_stable() {
    let dir = temp_dir("npz");
    let a = NpyArray::new(&[2, 3], &[1.0f32, 2.0, 3.0, 4.0, 5.0, 6.0]).unwrap();
    let b = NpyArray::new(&[4], &[1u8, 0, 1, 1]).unwrap();
    let (p1, p2) = (dir.join("a.npz"), dir.join("b.npz"));
    write_npz(&p1, &[("a", &a), ("b", &b)]).unwrap();
    write_npz(&p2, &[("a", &a), ("b", &b)]).unwrap();
    assert_eq!(std::fs::read(&p1).unwrap(), std::fs::read(&p2).unwrap());
    let back = read_npz(&p1).unwrap();
    assert_eq!(back.len(), 2);
    assert_eq!(back["a"], a);
    assert_eq!(back["b"], b);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn dataset_round_trips_through_the_loader() {
    let dir = temp_dir("dataset");
    let records: Vec<Record> = (0..4).map(|k| record(k, 150 + 7 * k as usize)).collect();
    let ds = Dataset {
        records: records.clone(),
        manifest: Some(serde_json::json!({"seed": 3})),
    };
    ds.save(&dir).unwrap();
    let back = Dataset::load(&dir).unwrap();
    assert_eq!(back, ds);
    let arrays = read_npz(&dir.join("data.npz")).unwrap();
    assert_eq!(arrays["points"].shape, vec![4, 100, 3]);
    assert_eq!(arrays["full_points"].shape, vec![150 + 157 + 164 + 171, 3]);
    assert_eq!(
        arrays["full_offsets"].values::<i64>("o").unwrap(),
        vec![0, 150, 307, 471, 642]
    );
    assert_eq!(
        arrays["palm_right"].values::<f64>("p").unwrap(),
        vec![0.0; 28]
    );
    assert_eq!(arrays["skill"].values::<i32>("s").unwrap(), vec![4; 4]);
    assert_eq!(arrays["mask"].dtype, Dtype::U8);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn loader_rejects_bad_records() {
    let dir = temp_dir("bad");
    let good = vec![record(0, 10), record(1, 12)];
    let path = dir.join("data.npz");
    let mutate = |name: &str, f: &dyn Fn(&mut NpyArray)| {
        let mut arrays = Dataset::arrays(&good).unwrap();
        for (n, a) in &mut arrays {
            if *n == name {
                f(a);
            }
        }
        let refs: Vec<(&str, &NpyArray)> = arrays.iter().map(|(n, a)| (*n, a)).collect();
        write_npz(&path, &refs).unwrap();
        Dataset::load_npz(&path)
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let nan = mutate("points", &|a| {
        a.data[0..4].copy_from_slice(&f32::NAN.to_le_bytes())
    });
    assert!(nan.contains("non-finite"), "{nan}");
    let quat = mutate("transform", &|a| {
        a.data[48..56].copy_from_slice(&3.0f64.to_le_bytes())
    });
    assert!(quat.contains("transform"), "{quat}");
    let palm = mutate("palm_right", &|a| {
        a.data[0..8].copy_from_slice(&1.0f64.to_le_bytes())
    });
    assert!(palm.contains("does not use"), "{palm}");
    let shape = mutate("mask", &|a| a.shape = vec![2, 50, 2]);
    assert!(shape.contains("mask"), "{shape}");
    let code = mutate("skill", &|a| {
        a.data[0..4].copy_from_slice(&9i32.to_le_bytes())
    });
    assert!(code.contains("unknown code 9"), "{code}");
    let missing = {
        let arrays = Dataset::arrays(&good).unwrap();
        let refs: Vec<(&str, &NpyArray)> = arrays
            .iter()
            .filter(|(n, _)| *n != "dims")
            .map(|(n, a)| (*n, a))
            .collect();
        write_npz(&path, &refs).unwrap();
        Dataset::load_npz(&path).unwrap_err().to_string()
    };
    assert!(missing.contains("dims"), "{missing}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Issue 14: only the first and last full-cloud offsets were checked, so a middle offset past
/// the full points (or one record's run ending beyond them) sliced out of bounds and panicked.
#[test]
fn a_full_cloud_offset_past_the_full_points_is_an_error_not_a_panic() {
    let dir = temp_dir("offsets");
    let good = vec![record(0, 10), record(1, 12), record(2, 3)];
    let path = dir.join("data.npz");
    for middle in [1_000i64, 23, i64::MAX / 3] {
        let mut arrays = Dataset::arrays(&good).unwrap();
        for (n, a) in &mut arrays {
            if *n == "full_offsets" {
                a.data[8..16].copy_from_slice(&middle.to_le_bytes());
            }
        }
        let refs: Vec<(&str, &NpyArray)> = arrays.iter().map(|(n, a)| (*n, a)).collect();
        write_npz(&path, &refs).unwrap();
        let e = Dataset::load_npz(&path).unwrap_err().to_string();
        assert!(e.contains("full_offsets"), "{middle}: {e}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn split_rule_is_disjoint_covers_every_size_and_ignores_edge_order() {
    let train = sizes_of(Split::Train, 0.03, 0.15);
    let test = sizes_of(Split::Test, 0.03, 0.15);
    // 25 lattice edges: C(27, 3) sorted triples.
    assert_eq!(train.len() + test.len(), 2925);
    let fraction = test.len() as f64 / 2925.0;
    assert!((0.15..0.25).contains(&fraction), "test fraction {fraction}");
    for d in &test {
        assert!(is_test_size(d));
        assert!(!train.contains(d), "{d:?} in both splits");
        let [a, b, c] = *d;
        for p in [[b, a, c], [c, b, a], [a, c, b], [b, c, a]] {
            assert!(is_test_size(&p), "order matters for {d:?}");
        }
        // Off-lattice by less than half a step: the same size.
        assert!(is_test_size(&[a + 0.002, b - 0.002, c]));
    }
    for d in &train {
        assert!(!is_test_size(d));
    }
}

#[test]
fn split_rule_is_stable() {
    // Pinned: a change here reshuffles which sizes are unseen, invalidating every dataset.
    assert_eq!(split::size_key(&[0.1, 0.03, 0.055]), [6, 11, 20]);
    assert_eq!(split::splitmix64(0), 0xe220_a839_7b1d_cdaf);
    let test = sizes_of(Split::Test, 0.03, 0.15);
    assert_eq!(test.len(), 601);
    let pinned: Vec<[f64; 3]> = test.into_iter().take(5).collect();
    assert_eq!(
        pinned,
        vec![
            [0.03, 0.03, 0.035],
            [0.03, 0.03, 0.045],
            [0.03, 0.03, 0.07],
            [0.03, 0.03, 0.11],
            [0.03, 0.035, 0.035],
        ]
    );
}

#[test]
fn sampled_sizes_belong_to_their_split_and_range() {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    for split in [Split::Train, Split::Test] {
        for _ in 0..500 {
            let d = sample_size(split, 0.03, 0.15, &mut rng).unwrap();
            assert_eq!(split::split_of(&d), split);
            assert!(d.iter().all(|e| (0.03 - 1e-12..=0.15 + 1e-12).contains(e)));
            for e in d {
                let k = e / split::LATTICE_M;
                assert!((k - k.round()).abs() < 1e-9, "{e} off the lattice");
            }
        }
    }
    assert!(sample_size(Split::Train, 0.031, 0.034, &mut rng).is_none());
}

#[test]
fn mask_marks_the_points_that_end_on_the_table() {
    // A box standing 0.1 tall, tipped 90° about y onto its side around its centroid.
    let c = Point3::new(0.4, 0.0, 0.05);
    let t = Translation3::new(0.45, 0.0, 0.03)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), std::f64::consts::FRAC_PI_2)
        * Translation3::from(-c.coords);
    // The turn maps an offset (x, y, z) from the centroid to (z, y, −x).
    let points = [
        Point3f::new(0.37, 0.0, 0.05),    // x = −0.03: ends at z = 0.06
        Point3f::new(0.43, 0.0, 0.05),    // x = +0.03: ends on the table
        Point3f::new(0.375, 0.01, 0.09),  // x = −0.025: ends at z = 0.055
        Point3f::new(0.422, -0.02, 0.01), // x = +0.022: ends at z = 0.008
    ];
    assert_eq!(
        table_mask(&points, &Isometry3::from(t), MASK_HEIGHT_M),
        vec![false, true, false, true]
    );
    let mut r = record(0, 0);
    assert_eq!(r.recomputed_mask(), r.mask);
    r.mask[0] = !r.mask[0];
    assert_ne!(r.recomputed_mask(), r.mask);
}

#[test]
fn validation_sizes_hold_out_every_test_size_and_about_a_fifth_of_the_train_sizes() {
    let train = sizes_of(Split::Train, 0.03, 0.15);
    let test = sizes_of(Split::Test, 0.03, 0.15);
    assert!(test.iter().all(is_validation_size));
    let held = train.iter().filter(|d| is_validation_size(d)).count();
    let share = held as f64 / train.len() as f64;
    assert!((0.15..0.25).contains(&share), "{held} of {}", train.len());
    // The edge order does not matter, and the rule is fixed.
    for d in train.iter().take(50) {
        assert_eq!(
            is_validation_size(d),
            is_validation_size(&[d[2], d[0], d[1]])
        );
    }
    let pinned: Vec<bool> = train.iter().take(12).map(is_validation_size).collect();
    let (f, t) = (false, true);
    assert_eq!(pinned, [f, f, f, t, f, t, f, f, f, f, t, f]);
}

/// CRC-32 (IEEE) of `bytes`, as zip stores it.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = (crc >> 1) ^ (0xedb8_8320 & (crc & 1).wrapping_neg());
        }
    }
    !crc
}

/// A stored zip whose one local entry (`name`, `data`) is named by every entry of `central`:
/// many directory entries pointing at the same bytes.
fn fanned_out_zip(name: &str, data: &[u8], central: &[&str]) -> Vec<u8> {
    let crc = crc32(data);
    let mut z = Vec::new();
    let local = |z: &mut Vec<u8>, n: &str| {
        z.extend_from_slice(&0x0403_4b50u32.to_le_bytes());
        z.extend_from_slice(&[20, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
        z.extend_from_slice(&crc.to_le_bytes());
        z.extend_from_slice(&(data.len() as u32).to_le_bytes());
        z.extend_from_slice(&(data.len() as u32).to_le_bytes());
        z.extend_from_slice(&(n.len() as u16).to_le_bytes());
        z.extend_from_slice(&0u16.to_le_bytes());
        z.extend_from_slice(n.as_bytes());
    };
    local(&mut z, name);
    z.extend_from_slice(data);
    let cd_start = z.len() as u32;
    for n in central {
        z.extend_from_slice(&0x0201_4b50u32.to_le_bytes());
        z.extend_from_slice(&[20, 0, 20, 0, 0, 0, 0, 0, 0, 0, 0, 0]);
        z.extend_from_slice(&crc.to_le_bytes());
        z.extend_from_slice(&(data.len() as u32).to_le_bytes());
        z.extend_from_slice(&(data.len() as u32).to_le_bytes());
        z.extend_from_slice(&(n.len() as u16).to_le_bytes());
        z.extend_from_slice(&[0; 8]);
        z.extend_from_slice(&[0; 4]);
        z.extend_from_slice(&0u32.to_le_bytes());
        z.extend_from_slice(n.as_bytes());
    }
    let cd_len = z.len() as u32 - cd_start;
    z.extend_from_slice(&0x0605_4b50u32.to_le_bytes());
    z.extend_from_slice(&[0; 4]);
    z.extend_from_slice(&(central.len() as u16).to_le_bytes());
    z.extend_from_slice(&(central.len() as u16).to_le_bytes());
    z.extend_from_slice(&cd_len.to_le_bytes());
    z.extend_from_slice(&cd_start.to_le_bytes());
    z.extend_from_slice(&0u16.to_le_bytes());
    z
}

/// Hardening 2, finding 5: a 1 MB `data.npz` whose 300 directory entries all point at one 1 MiB
/// array was read 300 times (308 MiB) before it failed. Entries of one name, or whose data
/// overlap, are refused after at most one array is read; names a dataset does not use are not
/// read at all.
#[test]
fn an_npz_whose_entries_share_their_data_is_refused_after_one_array() {
    let array = NpyArray::new(&[1 << 18], &vec![0.5f32; 1 << 18]).unwrap();
    let data = array.to_bytes();
    let read = |zip: &[u8]| crate::npy::read_npz_from(std::io::Cursor::new(zip), "fan.npz");
    // The zip reader keeps one central entry per name; either way one array at most is read.
    let same: Vec<&str> = vec!["points.npy"; 300];
    match read(&fanned_out_zip("points.npy", &data, &same)) {
        Ok(arrays) => assert_eq!(arrays.len(), 1, "one array of that name"),
        Err(e) => assert!(e.to_string().contains("two entries"), "{e}"),
    }
    let names: Vec<String> = (0..300).map(|i| format!("a{i}.npy")).collect();
    let mut central: Vec<&str> = vec!["points.npy"];
    central.extend(names.iter().map(String::as_str));
    let zip = fanned_out_zip("points.npy", &data, &central);
    match read(&zip) {
        Ok(arrays) => panic!("{} arrays read from one array's bytes", arrays.len()),
        Err(e) => assert!(
            e.to_string().contains("overlap") || e.to_string().contains("reading fan.npz"),
            "{e}"
        ),
    }
    // A dataset reads only its own arrays: the 300 others are never decoded.
    match Dataset::read_npz_records(std::io::Cursor::new(&zip), "fan.npz") {
        Ok(records) => panic!("{} records from a fanned-out archive", records.len()),
        Err(e) => assert!(e.to_string().contains("missing"), "{e}"),
    }
}
