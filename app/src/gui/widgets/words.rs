//! Words the widgets write: a count with its noun in the number it needs.

/// `n` and `noun`, plural unless one: "1 info", "3 warnings", "0 errors".
pub fn counted(n: usize, noun: &str) -> String {
    if n == 1 {
        format!("1 {noun}")
    } else {
        format!("{n} {noun}s")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn one_is_singular_and_the_rest_plural() {
        assert_eq!(counted(1, "info"), "1 info");
        assert_eq!(counted(0, "error"), "0 errors");
        assert_eq!(counted(12, "warning"), "12 warnings");
    }
}
