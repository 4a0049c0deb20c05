; The Sussman anomaly: C on A, goal A on B on C. Optimal length 6.
(define (problem sussman)
  (:domain blocksworld)
  (:objects a b c)
  (:init (clear c) (clear b) (on-table a) (on-table b) (on c a) (arm-empty))
  (:goal (and (on a b) (on b c))))
