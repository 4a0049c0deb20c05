; Report room r2 (all its devices on) and be back in the hall. Optimal length 7.
(define (problem lights-report)
  (:domain lights)
  (:objects r1 r2 - room l1 l2 - lamp f1 - fan)
  (:init (at hall) (door hall r1) (door r1 r2) (in l1 r2) (in f1 r2) (in l2 r1))
  (:goal (and (reported r2) (at hall))))
