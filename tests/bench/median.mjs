// The median of a list of numbers (the mean of the middle two for an even count), as the
// benchmark scripts report rounds.
export const median = (xs) => {
  const s = [...xs].sort((a, b) => a - b);
  return s.length % 2 ? s[(s.length - 1) / 2] : (s[s.length / 2 - 1] + s[s.length / 2]) / 2;
};
