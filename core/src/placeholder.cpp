namespace aga {}
