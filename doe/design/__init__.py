"""What a study is: its spec (factors, design, base config) and its two-level designs."""
