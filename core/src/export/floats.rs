//! Numbers as text exactly as Rust's `Display` writes them (no exponent, no
//! noise digits for an f32), from ryu's shortest digits, several times faster.

/// Appends `v` exactly as `Display` writes it, from ryu's shortest digits
/// (several times faster). The two differ only on a tie between two shortest
/// candidates: ryu rounds it to even, `Display` away from zero.
pub fn push_display<F>(buf: &mut Vec<u8>, v: F)
where
    F: ryu::Float + std::str::FromStr + PartialEq + std::fmt::LowerExp + Copy + Binary,
{
    let start = buf.len();
    push_plain(buf, ryu::Buffer::new().format(v));
    let text = &buf[start..];
    // A tie at one more decimal digit means v's exact expansion ends right
    // there, in a 5: v has exactly one more binary fraction bit than the
    // digits' decimal places (or is a large integer whose digits end in 0).
    let places = text
        .iter()
        .position(|&c| c == b'.')
        .map_or(0, |p| text.len() - p - 1);
    let bits = v.fraction_bits();
    let possible =
        bits == Some(places + 1) || (places == 0 && bits == Some(0) && text.last() == Some(&b'0'));
    if possible
        && let Some(up) = one_more_in_last_digit(text)
        && std::str::from_utf8(&up)
            .ok()
            .and_then(|t| t.parse::<F>().ok())
            == Some(v)
        && is_exact_tie(text, v)
    {
        buf.truncate(start);
        buf.extend_from_slice(&up);
    }
}

/// The binary layout of a float, for [`push_display`].
pub trait Binary {
    /// How many binary digits its exact value has after the point (0 for an
    /// integer); `None` for infinities.
    fn fraction_bits(&self) -> Option<usize>;
}

/// Fraction bits of `mantissa · 2^exponent`.
fn fraction_bits_of(mantissa: u64, exponent: i64) -> usize {
    if mantissa == 0 {
        return 0;
    }
    (-(exponent + i64::from(mantissa.trailing_zeros()))).max(0) as usize
}

impl Binary for f32 {
    fn fraction_bits(&self) -> Option<usize> {
        self.is_finite().then(|| {
            let bits = self.to_bits();
            let (exp, mant) = (i64::from((bits >> 23) & 0xff), u64::from(bits & 0x7f_ffff));
            match exp {
                0 => fraction_bits_of(mant, -149),
                e => fraction_bits_of(mant | 1 << 23, e - 150),
            }
        })
    }
}

impl Binary for f64 {
    fn fraction_bits(&self) -> Option<usize> {
        self.is_finite().then(|| {
            let bits = self.to_bits();
            let (exp, mant) = (((bits >> 52) & 0x7ff) as i64, bits & ((1 << 52) - 1));
            match exp {
                0 => fraction_bits_of(mant, -1074),
                e => fraction_bits_of(mant | 1 << 52, e - 1075),
            }
        })
    }
}

/// The plain decimal `text` with its last digit one higher (carrying), by magnitude.
fn one_more_in_last_digit(text: &[u8]) -> Option<Vec<u8>> {
    let mut up = text.to_vec();
    let mut i = up.len();
    loop {
        i = i.checked_sub(1)?;
        match up[i] {
            b'9' => up[i] = b'0',
            b'0'..=b'8' => {
                up[i] += 1;
                return Some(up);
            }
            b'.' => {}
            _ => {
                // Carried past the first digit (after a sign): one more digit.
                up.insert(i + 1, b'1');
                return Some(up);
            }
        }
        if i == 0 {
            up.insert(0, b'1');
            return Some(up);
        }
    }
}

/// Whether `v` lies exactly halfway between `text` and the next candidate up:
/// its exact decimal expansion is `text`'s digits, then a 5, then zeros.
fn is_exact_tie<F: std::fmt::LowerExp>(text: &[u8], v: F) -> bool {
    let significant: Vec<u8> = text
        .iter()
        .copied()
        .filter(u8::is_ascii_digit)
        .skip_while(|&d| d == b'0')
        .collect();
    let exact = format!("{:.40e}", v);
    let digits: Vec<u8> = exact
        .split('e')
        .next()
        .unwrap_or("")
        .bytes()
        .filter(u8::is_ascii_digit)
        .collect();
    digits.len() > significant.len()
        && digits.starts_with(&significant)
        && digits[significant.len()] == b'5'
        && digits[significant.len() + 1..].iter().all(|&d| d == b'0')
}

/// Appends ryu's shortest round-trip digits as `Display` writes them: never
/// an exponent, no ".0" on whole numbers ("1e-7" → "0.0000001", "1.0" → "1").
fn push_plain(buf: &mut Vec<u8>, ryu: &str) {
    let (sign, body) = match ryu.strip_prefix('-') {
        Some(rest) => ("-", rest),
        None => ("", ryu),
    };
    buf.extend_from_slice(sign.as_bytes());
    let Some((mantissa, exponent)) = body.split_once('e') else {
        buf.extend_from_slice(body.strip_suffix(".0").unwrap_or(body).as_bytes());
        return;
    };
    let exponent: i64 = exponent.parse().unwrap_or(0);
    let (int, frac) = mantissa.split_once('.').unwrap_or((mantissa, ""));
    let digits: Vec<u8> = int.bytes().chain(frac.bytes()).collect();
    let point = int.len() as i64 + exponent;
    if point <= 0 {
        buf.extend_from_slice(b"0.");
        buf.extend(std::iter::repeat_n(b'0', (-point) as usize));
        buf.extend_from_slice(&digits);
    } else if point as usize >= digits.len() {
        buf.extend_from_slice(&digits);
        buf.extend(std::iter::repeat_n(b'0', point as usize - digits.len()));
    } else {
        buf.extend_from_slice(&digits[..point as usize]);
        buf.push(b'.');
        buf.extend_from_slice(&digits[point as usize..]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_written_exactly_as_display_writes_them() {
        let mut random = gyrolens_testkit::random::Xorshift::new(0x9e37_79b9_7f4a_7c15u64);
        let mut next = || random.next();
        let mut f64s: Vec<f64> = (0..200_000).map(|_| f64::from_bits(next())).collect();
        let mut f32s: Vec<f32> = (0..200_000)
            .map(|_| f32::from_bits(next() as u32))
            .collect();
        // Magnitudes people write, where the plain and exponent forms meet.
        for k in -30..30 {
            let p = 10f64.powi(k);
            f64s.extend([p, -p, 1.5 * p, 1.0 / 3.0 * p, p - p * 1e-15]);
            f32s.extend([p as f32, -(p as f32), 1.5 * p as f32]);
        }
        f64s.extend([
            0.0,
            -0.0,
            1.0,
            f64::MAX,
            f64::MIN_POSITIVE,
            5e-324,
            f64::INFINITY,
        ]);
        f32s.extend([
            0.0,
            -0.0,
            f32::MAX,
            f32::MIN_POSITIVE,
            1e-45,
            f32::NEG_INFINITY,
        ]);
        let mut buf = Vec::new();
        for v in f64s.into_iter().filter(|v| !v.is_nan()) {
            buf.clear();
            push_display(&mut buf, v);
            assert_eq!(std::str::from_utf8(&buf).unwrap(), format!("{v}"), "{v:e}");
        }
        for v in f32s.into_iter().filter(|v| !v.is_nan()) {
            buf.clear();
            push_display(&mut buf, v);
            assert_eq!(std::str::from_utf8(&buf).unwrap(), format!("{v}"), "{v:e}");
        }
    }
}
