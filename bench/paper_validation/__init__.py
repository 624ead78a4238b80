"""The pieces of bench/validate_paper.py: what is integrated (runs), section 9 (maps_section), the tables in
words (wording) and the markdown of sections 1-8 (markdown)."""
