//! Quoting input in messages: every error that echoes what a user typed or sent (an option's
//! value, a line of actions, a key of a configuration) quotes it through [`excerpt`], so that a
//! huge input never comes back whole.

/// The start of `text` for an error message: at most 60 characters, so that a message never
/// echoes a whole (possibly huge) input.
pub fn excerpt(text: &str) -> String {
    match text.char_indices().nth(60) {
        Some((cut, _)) => format!("{}…", &text[..cut]),
        None => text.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::excerpt;

    #[test]
    fn a_long_input_is_cut_to_60_characters_on_a_character_boundary() {
        assert_eq!(excerpt("short"), "short");
        let sixty = "é".repeat(60);
        assert_eq!(excerpt(&sixty), sixty);
        assert_eq!(excerpt(&"é".repeat(1000)), format!("{sixty}…"));
    }
}
