; The dictionary goes to the office, the paycheck comes home. Optimal length 5.
(define (problem briefcase-swap)
  (:domain briefcase)
  (:objects home office - location dictionary paycheck - portable)
  (:init (is-at home) (at dictionary home) (at paycheck office))
  (:goal (and (at dictionary office) (at paycheck home) (is-at home))))
