use super::*;
use proptest::prelude::*;

fn fast(text: &str) -> Option<f64> {
    match fast_tab_field(text.as_bytes(), 0) {
        Some((Value::Number(v), end)) => {
            assert_eq!(end, text.len());
            Some(v)
        }
        _ => None,
    }
}

#[test]
fn fast_path_takes_plain_decimals_and_leaves_the_rest() {
    assert_eq!(fast("3532.741943359375"), Some(3532.741943359375));
    assert_eq!(fast("-0.0517"), Some(-0.0517));
    assert_eq!(fast(" 12 "), Some(12.0));
    assert_eq!(fast("+.5"), Some(0.5));
    assert_eq!(fast("7."), Some(7.0));
    assert_eq!(fast("1e5"), None);
    assert_eq!(fast("NaN"), None);
    assert_eq!(fast("."), None);
    assert_eq!(fast("-"), None);
    assert_eq!(fast("12345678901234567890"), None);
    assert!(matches!(
        fast_tab_field(b"\t1", 0),
        Some((Value::Missing, 0))
    ));
    assert!(matches!(
        fast_tab_field(b"  ", 0),
        Some((Value::Missing, 2))
    ));
}

proptest! {
    #[test]
    fn fast_path_equals_the_full_parser(
        sign in prop_oneof![Just(""), Just("-"), Just("+")],
        int in "[0-9]{0,17}",
        frac in proptest::option::of("[0-9]{0,20}"),
    ) {
        let text = match &frac {
            Some(f) => format!("{sign}{int}.{f}"),
            None => format!("{sign}{int}"),
        };
        let full: Option<f64> = text.parse().ok();
        if let Some(v) = fast(&text) {
            prop_assert_eq!(Some(v), full, "{}", text);
        }
        // Whatever the fast path passes on, the row reader still reads.
        match parse_value(text.as_bytes()) {
            Some(Value::Number(v)) => prop_assert_eq!(Some(v), full, "{}", text),
            _ => prop_assert!(full.is_none(), "{}", text),
        }
    }

    #[test]
    fn the_row_path_equals_the_full_parser(
        sign in prop_oneof![Just(""), Just("-"), Just("+")],
        int in "[0-9]{0,10}",
        frac in proptest::option::of("[0-9]{0,20}"),
        after in prop_oneof![Just(""), Just("\t"), Just("\t12.5"), Just("x"), Just(" ")],
    ) {
        let field = match &frac {
            Some(f) => format!("{sign}{int}.{f}"),
            None => format!("{sign}{int}"),
        };
        let text = format!("{field}{after}");
        let full: Option<f64> = field.parse().ok();
        if !field.is_empty() && let Some((v, end)) = plain_decimal(text.as_bytes(), 0, text.len()) {
            prop_assert_eq!(Some(v), full, "{:?}", text);
            prop_assert_eq!(end, field.len(), "{:?}", text);
            prop_assert!(after.is_empty() || after.starts_with('\t'), "{:?}", text);
        }
    }

    #[test]
    fn rows_read_as_a_field_by_field_model_reads_them(
        rows in proptest::collection::vec(
            proptest::collection::vec(
                prop_oneof![
                    8 => Just("0"), 3 => Just(""), 1 => Just("-0"), 1 => Just("0.0"),
                    1 => Just("00"), 1 => Just("2.5"), 1 => Just("-1"), 1 => Just("0 "),
                    1 => Just(" 0"), 1 => Just("1e2"), 1 => Just("nan"),
                ],
                6,
            ),
            1..6,
        ),
        trailing_tab in any::<bool>(),
        zeros_are_missing in any::<bool>(),
    ) {
        // Two markers; `0 0 0` triples (the fast path's shortcut) among
        // everything that is near them but not them.
        let mut text = String::from(
            "PathFileType\t4\t(X/Y/Z)\tp.trc\nDataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\n\
             100\t100\t1\t2\tmm\nFrame#\tTime\tA\t\t\tB\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n",
        );
        for (r, row) in rows.iter().enumerate() {
            text += &format!("{}\t{}\t{}{}\n", r + 1, r, row.join("\t"), if trailing_tab { "\t" } else { "" });
        }
        let file = read(text.as_bytes(), &ReadOptions { zeros_are_missing }).unwrap();
        let mut zero_samples = 0;
        for (r, row) in rows.iter().enumerate() {
            for m in 0..2 {
                let values: Vec<Option<f64>> = row[3 * m..3 * m + 3]
                    .iter()
                    .map(|f| f.trim().parse::<f64>().ok().filter(|v| !v.is_nan()))
                    .collect();
                let expected = match values[..] {
                    [Some(x), Some(y), Some(z)] if [x, y, z] == [0.0; 3] => {
                        zero_samples += 1;
                        (!zeros_are_missing).then_some(DVec3::new(x, y, z))
                    }
                    [Some(x), Some(y), Some(z)] => Some(DVec3::new(x, y, z)),
                    _ => None,
                };
                let got = file.motion.position(r, m);
                prop_assert_eq!(
                    got.map(|p| p.to_array().map(f64::to_bits)),
                    expected.map(|p| p.to_array().map(f64::to_bits)),
                    "row {} marker {} in {:?}", r, m, text
                );
            }
        }
        let reported = file.warnings.iter().find(|w| w.code == WarningCode::ZeroSamples);
        match reported {
            Some(w) => prop_assert!(w.message.starts_with(&format!("{zero_samples} sample")), "{}", w.message),
            None => prop_assert_eq!(zero_samples, 0),
        }
    }

    #[test]
    fn any_f64_written_shortest_reads_back(v in any::<f64>().prop_filter("finite", |v| v.is_finite())) {
        let text = format!("{v}");
        match parse_value(text.as_bytes()) {
            Some(Value::Number(back)) => prop_assert_eq!(back, v),
            _ => prop_assert!(false, "{} did not read", text),
        }
    }
}
