//! OpenFAST / FAST import on excerpts of files the codes wrote (see `tests/fixtures/README.md`),
//! with hand-checked conversions, and the sign rule's independence of spelling.

use std::path::PathBuf;

use fom_sim::loads::openfast::{read_openfast, OpenFastImport};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures")
        .join(name)
}

#[test]
fn fast_v8_file_with_latin1_units_is_read() {
    let p = fixture("fast8_certtest13_head.out");
    // The file really holds the Latin-1 byte, as FAST writes it: not UTF-8.
    let bytes = std::fs::read(&p).unwrap();
    assert!(bytes.contains(&0xB7) && std::str::from_utf8(&bytes).is_err());
    let imp = OpenFastImport::default()
        .with_channels("fx=LSShftFys,fy=LSShftFzs,mx=YawBrMxn,my=YawBrMyn")
        .unwrap();
    let h = read_openfast(&p, &imp).unwrap();
    assert_eq!(h.len(), 6);
    // Hand values from the file's rows: kN → N, kN·m → N·m, taken as loads.
    assert_eq!(h.time, vec![0.0, 0.05, 0.1, 0.15, 0.2, 0.25]);
    assert_eq!(h.fx[1], 3.537e3);
    assert_eq!(h.fy[2], -2.607e5);
    assert_eq!(h.mx[0], -1.537e3);
    assert_eq!(h.my[5], -7.145e5);
}

#[test]
fn subdyn_driver_unit_row_without_parentheses_is_read() {
    let p = fixture("subdyn_sd_force_head.out");
    let imp = OpenFastImport::default()
        .with_channels("fx=IntfFXss,fy=IntfFXss,mx=IntfMYss,my=IntfMYss")
        .unwrap();
    let h = read_openfast(&p, &imp).unwrap();
    assert_eq!(h.len(), 6);
    assert_eq!(h.time[3], 0.03);
    assert_eq!(h.fx[3], 1.371883);
    assert_eq!(h.my[5], 6.905278);
}

/// A small file with a negated tower-base channel and a late start (the shift to t = 0).
const NEGATED: &str = "FAST v7 style output\n\
Time\t-TwrBsFxt\tTwrBsFyt\tTwrBsMxt\tTwrBsMyt\n\
(s)\t(kN)\t(kN)\t(kN\u{b7}m)\t(kN\u{b7}m)\n\
30.000\t-1.0E+03\t2.0\t3.0\t4.0E+04\n\
30.012\t-1.5E+03\t2.0\t3.0\t4.5E+04\n\
30.024\t-2.0E+03\t2.0\t3.0\t5.0E+04\n";

#[test]
fn one_sign_per_quantity_however_the_channel_is_spelled() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("neg.out");
    std::fs::write(&p, NEGATED).unwrap();
    let read =
        |spec: &str| read_openfast(&p, &OpenFastImport::default().with_channels(spec).unwrap());
    let plain = read("fx=TwrBsFxt,fy=TwrBsFyt,mx=TwrBsMxt,my=TwrBsMyt").unwrap();
    let spelled = read("fx=-TwrBsFxt,fy=TwrBsFyt,mx=TwrBsMxt,my=TwrBsMyt").unwrap();
    // The column holds −TwrBsFxt; the load is TwrBsFxt = +1000 kN, by either name.
    assert_eq!(plain.fx, vec![1.0e6, 1.5e6, 2.0e6]);
    assert_eq!(spelled, plain);
    // Times shifted to 0 without float noise (30.012 − 30 is not 0.01200000000000045).
    assert_eq!(plain.time, vec![0.0, 0.012, 0.024]);
}

#[test]
fn a_one_row_file_names_its_row() {
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("one.out");
    let one: String = NEGATED.lines().take(4).map(|l| format!("{l}\n")).collect();
    std::fs::write(&p, one).unwrap();
    let e = read_openfast(
        &p,
        &OpenFastImport::default()
            .with_channels("fx=TwrBsFxt,fy=TwrBsFyt,mx=TwrBsMxt,my=TwrBsMyt")
            .unwrap(),
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("one.out:4") && e.contains("1 data rows"), "{e}");
}
